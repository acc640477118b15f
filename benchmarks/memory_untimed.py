"""What object asks answer on a KB without times: the built-in household KB (every observation
untimed), each object asked for its location. Reports how many answers say they rest on untimed
data only, the spread of their top probability, and how often the top answer is the place the
object was most often reported in (its habit), against the place of its last row in the file (what
an import timestamp would have made its "last sighting").

    .venv/bin/python benchmarks/memory_untimed.py --json docs/results/object-memory-untimed.json
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections import Counter
from pathlib import Path

from linkkb.knowledge_base import KnowledgeBase


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reasoner", default="cooccur")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    kb = KnowledgeBase.from_sources([], "link")
    place = kb.schema.domain.place
    by_object: dict[str, list[str]] = {}
    for o in kb.observations():
        by_object.setdefault(o.object_id, []).extend(v for r, v in o.pairs if r == place)
    top, untimed, habit, last, n = [], 0, 0, 0, 0
    for oid, reports in by_object.items():
        if not reports:
            continue
        d = kb.ask({}, place, object=oid, reasoner=args.reasoner)
        n += 1
        untimed += bool(d.untimed and d.last_seen is None)
        top.append(float(d.probs[0]))
        counts = Counter(reports)
        habit += counts[d.best] == max(counts.values())
        last += d.best == reports[-1]
    kb.close()
    row = {"kb": "built-in household (no times)", "objects": n, "untimed_answers": untimed,
           "top_p_median": statistics.median(top), "top_p_max": max(top),
           "top_is_most_reported": habit, "top_is_last_row": last, "reasoner": args.reasoner}
    print(f"{n} objects: {untimed} answers untimed (no last sighting); top probability median "
          f"{row['top_p_median']:.3f}, max {row['top_p_max']:.3f}; top = most reported place for {habit}, "
          f"= the place of its last row for {last}")
    if args.json:
        Path(args.json).write_text(json.dumps(row, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
