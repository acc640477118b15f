"""The ``object-tracking`` task on temporal worlds: DEV to choose, TEST to quote. ``--worlds
household``: the temporal household world (DEV seeds 0-2, TEST 100-102); ``--worlds family``: the
temporal versions of the generated families (DEV seeds 0-9, TEST 100-119). Per bin of time since the
object was last seen: MRR and NLL of the temporal reasoner, the last-seen and habit-only baselines
and the exact filter (the ceiling), micro-averaged over the worlds' test questions, and each
method's MRR as a ratio to the filter's. ``--habits``: the same worlds with personal habits
(:mod:`linkkb.ontology.generators.habits`; objects with a home place and a stickiness).

    .venv/bin/python benchmarks/object_tracking.py --family dev
    .venv/bin/python benchmarks/object_tracking.py --family test --out docs/results/object-tracking-household-test
    .venv/bin/python benchmarks/object_tracking.py --worlds family --family test \
        --out docs/results/object-tracking-family-test
    .venv/bin/python benchmarks/object_tracking.py --family test --habits \
        --out docs/results/object-tracking-household-habits-test

Writes OUT.json (every world's result and the pooled table) and OUT.txt (the pooled table).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from linkkb.ontology.generators.family import family_seeds, generate_world
from linkkb.ontology.generators.temporal import TemporalHousehold
from linkkb.ontology.generators.temporal_family import TemporalFamily
from linkkb.reasoners.evaluation.tracking import BINS, METHODS, evaluate_tracking

SEEDS = {"dev": (0, 1, 2), "test": (100, 101, 102)}


def pool(results: list[dict]) -> list[dict]:
    """Micro-average of every bin over the worlds (weights: questions per world and bin)."""
    rows = []
    for i, (_, _, name) in enumerate(list(BINS) + [(0, 0, "all")]):
        cells = [r["bins"][i] if name != "all" else r["overall"] for r in results]
        n = sum(c["n"] for c in cells)
        row = {"bin": name, "n": n}
        for m in METHODS:
            row[m] = {k: sum(c[m][k] * c["n"] for c in cells if c["n"]) / max(n, 1) for k in ("mrr", "nll")}
        rows.append(row)
    return rows


def table(rows: list[dict], title: str) -> str:
    head = f"{'since last seen':<14} {'n':>5}  " + "  ".join(f"{m + ' MRR':>14} {'NLL':>6}" for m in METHODS)
    lines = [title, head + "   temporal/filter  last-seen/filter  habit/filter  own/filter"]
    for r in rows:
        f = r["filter"]["mrr"]
        cells = "  ".join(f"{r[m]['mrr']:>14.3f} {r[m]['nll']:>6.3f}" for m in METHODS)
        lines.append(f"{r['bin']:<14} {r['n']:>5}  {cells}   {r['temporal']['mrr'] / f:>15.3f}  "
                     f"{r['last-seen']['mrr'] / f:>16.3f}  {r['habit']['mrr'] / f:>12.3f}  {r['own']['mrr'] / f:>10.3f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=sorted(SEEDS), default="dev")
    ap.add_argument("--worlds", choices=("household", "family"), default="household")
    ap.add_argument("--objects", type=int, default=200, help="objects per world (default 200)")
    ap.add_argument("--static", default="cooccur", help="static reasoner (default cooccur)")
    ap.add_argument("--min-transitions", type=int, default=None,
                    help="persistence: fewest transitions of a class for its own rates (default: the reasoner's)")
    ap.add_argument("--habits", action="store_true", help="worlds whose objects have personal habits")
    ap.add_argument("--habit-model", choices=("dirichlet", "home"), default=None,
                    help="persistence: how own reports move the static answer (default: the reasoner's)")
    ap.add_argument("--out", type=Path, default=None, help="write OUT.json and OUT.txt")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if args.worlds == "household":
        seeds = SEEDS[args.family]
        worlds = (TemporalHousehold(s, n_objects=args.objects, habits=args.habits) for s in seeds)
    else:
        seeds = family_seeds(args.family)
        worlds = (TemporalFamily(generate_world(s), habits=args.habits) for s in seeds)
    results = []
    for s, w in zip(seeds, worlds):
        cfg = {} if args.min_transitions is None else {"min_transitions": args.min_transitions}
        if args.habit_model is not None:
            cfg["habits"] = args.habit_model
        results.append(evaluate_tracking(w, static=args.static, seed=s, temporal_config=cfg).as_dict())
        print(f"{w.name}: {results[-1]['info']['questions']} questions", file=sys.stderr)
    rows = pool(results)
    cmd = "benchmarks/object_tracking.py " + " ".join(argv if argv is not None else sys.argv[1:])
    kind = f"{args.worlds}{' with personal habits' * args.habits}"
    size = f"{args.objects} objects each" if args.worlds == "household" else "the family's own sizes"
    text = table(rows, f"object-tracking, temporal {kind} {args.family.upper()} seeds "
                       f"{list(seeds)}, {size}, static {args.static} "
                       f"({time.perf_counter() - t0:.0f} s)\n{cmd}")
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        doc = {"command": cmd, "habits": args.habits, "pooled": rows, "worlds": results}
        Path(f"{args.out}.json").write_text(json.dumps(doc, indent=2) + "\n")
        Path(f"{args.out}.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
