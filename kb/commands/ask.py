"""``linkkb ask``: answer a partial query with a ranked distribution."""

from __future__ import annotations

import argparse
import json

from .common import add_data_arguments, note

NAME = "ask"
HELP = ('answer a partial query, e.g. linkkb ask "class=cup material=glass" --target location, '
        'or a command: linkkb ask "find a clean glass cup"')


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("known", nargs="?", default="", help='known pairs: "role=value role=value ..." (may be empty), '
                   'or a command in words ("find a clean glass cup")')
    p.add_argument("--target", default=None, help="target role, or several separated by commas (room,location); "
                   "a command in words chooses its own")
    p.add_argument("--partial", action="store_true", help="answer a command even when some words were not understood")
    p.add_argument("--reasoner", default="link-ar", help="registered reasoner to train on the data (default link-ar)")
    p.add_argument("--model", default=None, metavar="DIR", help="use a saved model folder instead of training")
    add_data_arguments(p)
    p.add_argument("--top", type=int, default=5, help="how many values to show (default 5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print the distribution as JSON")


def run(args: argparse.Namespace) -> int:
    from linkkb.knowledge_base import KnowledgeBase
    from linkkb.sources import load_observations

    from linkkb.ontology import QueryError

    from .ask_command import check_command, is_command

    command = args.target is None and is_command(args.known)
    if args.target is None and not command:
        raise QueryError('give --target ROLE for role=value pairs (or ask in words: linkkb ask "find a cup")')
    schema, observations = load_observations(args.data, args.schema, report=note)
    if command:
        check_command(schema, args.known, args.partial)      # unknown words stop it before any training
    kb = KnowledgeBase(schema=schema, name="household" if not args.data else "")
    kb.observe(observations)
    if args.model:
        name = kb.use(args.model)
    else:
        note(f"training {args.reasoner} on {len(observations)} observations (seed {args.seed}) ...")
        kb.train(args.reasoner, seed=args.seed)
        name = args.reasoner
    if command:
        from .ask_command import answer_command

        return answer_command(kb, args.known, name, args.top, args.json, args.partial, note)
    targets = [t.strip() for t in args.target.split(",") if t.strip()]
    target = targets[0] if len(targets) == 1 else targets
    dist = kb.ask(args.known, target=target, reasoner=name, top_k=args.top)
    if args.json:
        print(json.dumps(dist.as_dict()))
    else:
        print(f"{{{args.known or ''}}} -> {', '.join(targets)} ? ({name})")
        print(dist.table(args.top))
    return 0
