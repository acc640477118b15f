"""Speed of the object memory: ``kb.find`` over many known objects and an object-anchored ``kb.ask``.

Targets: ``find`` over 1,000 known objects with 100 sightings each in <= 50 ms; an object-anchored
ask in <= 5 ms. The KB holds copies of a temporal household world (``--base`` objects with about
``--sightings`` sightings each, copied under new object ids and shifted in time until there are
``--objects`` objects). Timings are medians of repeated calls after one warm-up call (the first
call reads the histories and fits the temporal reasoner; it is reported separately).

    .venv/bin/python benchmarks/object_memory.py                       # 1000 objects x 100 sightings
    .venv/bin/python benchmarks/object_memory.py --objects 200 --sightings 20 --json out.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology.generators.temporal import TemporalHousehold, iso_time, parse_seconds


def world(base: int, objects: int, sightings: int) -> tuple[list, object]:
    """``objects`` objects: copies of a ``base``-object world under new ids, shifted in time."""
    w = TemporalHousehold(0, n_objects=base, sightings=sightings)
    obs = w.sample()[0]
    out = []
    for copy in range((objects + base - 1) // base):
        shift = copy * 3600.0
        for o in obs:
            oid = int(o.object_id) + copy * base
            if oid < objects:
                out.append(replace(o, object_id=str(oid), instance_id=f"{oid}-{o.instance_id}",
                                   time=iso_time(parse_seconds(o.time) + shift)))
    return out, w.schema


def median_ms(fn, n: int) -> float:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1000)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=int, default=1000)
    ap.add_argument("--sightings", type=int, default=100)
    ap.add_argument("--base", type=int, default=100, help="objects drawn before copying (default 100)")
    ap.add_argument("--reasoner", default="cooccur")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    obs, schema = world(args.base, args.objects, args.sightings)
    kb = KnowledgeBase(schema=schema)
    kb.observe(obs)
    t_load = time.perf_counter() - t0
    t = time.perf_counter()
    kb.find("class=cup cleanliness=clean", reasoner=args.reasoner)
    t_first = time.perf_counter() - t
    res = {"objects": args.objects, "observations": len(obs), "reasoner": args.reasoner,
           "load_seconds": t_load, "first_find_seconds": t_first,
           "find_ms": median_ms(lambda: kb.find("class=cup cleanliness=clean", reasoner=args.reasoner), 20),
           "find_soft_ms": median_ms(lambda: kb.find({"class": {"cup": 1.0, "bowl": 1.0}}, reasoner=args.reasoner), 20),
           "ask_ms": median_ms(lambda: kb.ask({}, "location", object="7", at="2027-01-20T10:00:00Z",
                                              reasoner=args.reasoner), 200)}
    ids = [str(i) for i in range(0, args.objects, max(1, args.objects // 50))]
    t = time.perf_counter()
    for oid in ids:
        kb.ask({}, "location", object=oid, reasoner=args.reasoner)
    res["ask_new_object_ms"] = (time.perf_counter() - t) * 1000 / len(ids)
    kb.close()
    print(f"{res['objects']} objects, {res['observations']} observations (load {t_load:.1f} s; first find, "
          f"reading the histories and fitting: {t_first:.1f} s)")
    print(f"find: {res['find_ms']:.1f} ms (soft class: {res['find_soft_ms']:.1f} ms); object ask: "
          f"{res['ask_ms']:.2f} ms repeated, {res['ask_new_object_ms']:.2f} ms for an object not asked before")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
