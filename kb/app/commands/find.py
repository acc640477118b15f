"""``linkkb find "class=cup cleanliness=clean" --kb DIR``: which known object fits, and where to look.

Ranks the KB's known objects by the probability that each matches the description at ``--at``
(default: the KB's latest sighting), from each object's history and the learned knowledge
(:meth:`linkkb.knowledge_base.KnowledgeBase.find`). A description in words ("the red cup") is read
by the language adapter's parser first.
"""

from __future__ import annotations

import argparse
import json

from linkkb.app.commands.common import add_data_arguments, add_kb_argument, note, positive_int

NAME = "find"
HELP = 'rank the known objects that match a description now, e.g. linkkb find "class=cup cleanliness=clean"'
DEFAULT_REASONER = "cooccur"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("description", help='role=value pairs ("class=cup color=red") or words ("the red cup")')
    p.add_argument("--at", default=None, metavar="TIME", help="ISO-8601 time (default: the KB's latest sighting)")
    p.add_argument("--reasoner", default=DEFAULT_REASONER,
                   help=f"static reasoner for the long-run habits (default {DEFAULT_REASONER})")
    add_kb_argument(p)
    add_data_arguments(p)
    p.add_argument("--top", type=positive_int, default=5, help="how many objects to show (default 5)")
    p.add_argument("--json", action="store_true", help="print the ranking as JSON")


def run(args: argparse.Namespace) -> int:
    from linkkb.adapters.language.resolve import description_query
    from linkkb.knowledge_base import KnowledgeBase

    if args.kb is not None:
        kb = KnowledgeBase(path=args.kb, read_only=True, lock_timeout=args.lock_timeout, report=note)
    else:
        kb = KnowledgeBase.from_sources(args.data, args.schema, report=note)
    try:
        query = description_query(kb.schema, args.description)
        found = kb.find(query, at=args.at, reasoner=args.reasoner, top_k=args.top)
    finally:
        kb.close()
    if args.json:
        print(json.dumps([f.as_dict() for f in found]))
        return 0
    if not found:
        print(f"no known object matches {args.description!r} (no object with time-stamped sightings "
              "gives the description a probability above zero)")
        return 0
    print(f"{'object':<10} {'p(match)':>8}  {'look in':<36} {'p(place)':>8}  last seen")
    for f in found:
        place = " / ".join(f.place.values())
        print(f"{f.object_id:<10} {f.probability:>8.3f}  {place:<36} {f.place_probability:>8.3f}  {f.last_seen}")
    return 0
