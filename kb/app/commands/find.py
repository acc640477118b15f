"""``linkkb find "class=cup cleanliness=clean" --kb DIR``: which known object fits, and where to look.

Ranks the KB's known objects by the probability that each matches the description at ``--at``
(default: the KB's latest sighting), from each object's history and the learned knowledge
(:meth:`linkkb.knowledge_base.KnowledgeBase.find`). A description in words ("the red cup") is read
by the language adapter's parser, as ``kb.find`` and ``POST /find`` read it. The static reasoner is
object memory's default (the KB folder's stored static model, else cooccur) unless ``--reasoner``.
"""

from __future__ import annotations

import argparse
import json

from .common import add_data_arguments, add_store_arguments, answering_kb, note, positive_int

NAME = "find"
HELP = 'rank the known objects that match a description now, e.g. linkkb find "class=cup cleanliness=clean"'


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("description", help='role=value pairs ("class=cup color=red") or words ("the red cup")')
    p.add_argument("--at", default=None, metavar="TIME", help="ISO-8601 time (default: the KB's latest sighting)")
    p.add_argument("--reasoner", default=None,
                   help="static reasoner for the long-run habits (default: the stored static model, else cooccur)")
    add_store_arguments(p)
    add_data_arguments(p)
    p.add_argument("--top", type=positive_int, default=5, help="how many objects to show (default 5)")
    p.add_argument("--json", action="store_true", help="print the ranking as JSON")


def run(args: argparse.Namespace) -> int:
    from linkkb.memory.defaults import description_query, memory_reasoner_name, untrained

    kb = answering_kb(args)
    try:
        query = description_query(kb.schema, args.description)     # unknown words stop it before training
        name = memory_reasoner_name(kb.models, args.reasoner)
        if untrained(kb.models, name):
            note(f"training {name} on {len(kb)} observations (not stored; keep one with linkkb train) ...")
        found = kb.find(query, at=args.at, reasoner=name, top_k=args.top)
    finally:
        kb.close()
    if args.json:
        print(json.dumps([f.as_dict() for f in found]))
        return 0
    if not found:
        print(f"no known object matches {args.description!r} (no known object gives the description a "
              "probability above zero)")
        return 0
    print(f"{'object':<10} {'p(match)':>8}  {'look in':<36} {'p(place)':>8}  last seen")
    for f in found:
        place = " / ".join(f.place.values())
        print(f"{f.object_id:<10} {f.probability:>8.3f}  {place:<36} {f.place_probability:>8.3f}  "
              f"{f.last_seen or 'untimed'}")
    for f in found:
        if f.note:
            print(f"note: object {f.object_id}: {f.note}")
    return 0
