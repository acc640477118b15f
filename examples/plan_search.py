"""Plan where to look for an object: a command in words -> KB search -> the visiting order over a home
graph that minimises the expected travel until the object is found.

    python examples/plan_search.py "find a clean glass cup"                 # bayes: no training
    python examples/plan_search.py "bring me a cold can" --reasoner link-ar # trains LINK-AR (~30 s)

The home is ``linkkb.adapters.planner.home.EXAMPLE`` (rooms, doors, furniture, travel costs in
metres); pass ``--home FILE.json`` with the same shape for your own.
"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", help='e.g. "find a clean glass cup"')
    ap.add_argument("--reasoner", default="bayes", help="bayes (exact, the built-in world), link-ar, cooccur, ...")
    ap.add_argument("--home", default=None, help="a home JSON file (default: the example apartment)")
    ap.add_argument("--exact", type=int, default=10, help="plan the N most probable places exactly (default 10)")
    args = ap.parse_args(argv)

    from linkkb.adapters.language import CommandParser
    from linkkb.adapters.planner import example_home, home_from_dict, plan_search
    from linkkb.knowledge_base import KnowledgeBase
    from linkkb.io.sources import builtin_observations

    kb = KnowledgeBase("link", name="household")
    parse = CommandParser(kb.schema).parse(args.command)
    query = parse.query(kb.schema)                       # raises, naming words it did not understand
    if args.reasoner != "bayes":
        kb.observe(builtin_observations())
        print(f"training {args.reasoner} on the built-in world ...", file=sys.stderr)
        kb.train(args.reasoner, seed=0)
    else:
        kb.observe(builtin_observations()[:1])            # bayes knows the world's network; nothing to learn
    result = kb.search(query, reasoner=args.reasoner, top_k=None)
    home = home_from_dict(json.loads(open(args.home).read())) if args.home else example_home()
    plan = plan_search(home, {h.values: h.probability for h in result}, exact_limit=args.exact)
    print(f"{args.command!r} -> {parse.as_dict()}  ({result.reasoner}, {result.mode})")
    print(f"start: {home.graph['start']}")
    print(plan.table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
