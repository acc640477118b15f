"""``linkkb ask``: answer a partial query with a ranked distribution."""

from __future__ import annotations

import argparse
import json

from .common import add_data_arguments, note

NAME = "ask"
HELP = 'answer a partial query, e.g. linkkb ask "class=cup material=glass" --target location'


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("known", nargs="?", default="", help='known pairs: "role=value role=value ..." (may be empty)')
    p.add_argument("--target", required=True, help="target role, or several separated by commas (room,location)")
    p.add_argument("--reasoner", default="link-ar", help="registered reasoner to train on the data (default link-ar)")
    p.add_argument("--model", default=None, metavar="DIR", help="use a saved model folder instead of training")
    add_data_arguments(p)
    p.add_argument("--top", type=int, default=5, help="how many values to show (default 5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print the distribution as JSON")


def run(args: argparse.Namespace) -> int:
    from linkkb.knowledge_base import KnowledgeBase
    from linkkb.sources import load_observations

    schema, observations = load_observations(args.data, args.schema, report=note)
    kb = KnowledgeBase(schema=schema)
    kb.observe(observations)
    targets = [t.strip() for t in args.target.split(",") if t.strip()]
    target = targets[0] if len(targets) == 1 else targets
    if args.model:
        name = kb.use(args.model)
    else:
        note(f"training {args.reasoner} on {len(observations)} observations (seed {args.seed}) ...")
        kb.train(args.reasoner, seed=args.seed)
        name = args.reasoner
    dist = kb.ask(args.known, target=target, reasoner=name, top_k=args.top)
    if args.json:
        print(json.dumps(dist.as_dict()))
    else:
        print(f"{{{args.known or ''}}} -> {', '.join(targets)} ? ({name})")
        print(dist.table(args.top))
    return 0
