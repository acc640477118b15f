"""Quick DEV-family loop for choosing reasoner defaults; prints one line per world and reasoner.

Unfiltered missing-one MRR on the test split of each world as a ratio to the exact ``bayes``
posterior, NLL (and its ratio to bayes'), top-1 ECE (10 bins), training seconds, the steps trained,
the search's choice, and the three roles furthest below bayes. Cheaper than ``benchmarks/worlds.py``
(no filtering, no known-k, results as they come), for trying ideas on DEV worlds only; quote figures
from ``benchmarks/worlds.py --family test``.

    .venv/bin/python benchmarks/dev_worlds.py --worlds 0,2,4 --reasoners link-ae,logreg
    .venv/bin/python benchmarks/dev_worlds.py --reasoners link-ar --set link-ar.d_model=64
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np


def ece(probs: np.ndarray, true: np.ndarray) -> float:
    """ECE of the top-1 answers of (n, V) probabilities (``linkkb.reasoners.metrics.ece``)."""
    from linkkb.reasoners.metrics import ece as top1_ece

    return top1_ece(probs.max(1), probs.argmax(1) == true)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worlds", default="0,1,2,3,4,5,6,7,8,9", help="DEV world seeds (0-9)")
    ap.add_argument("--reasoners", default="link-ae,link-ar,logreg")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--household", action="store_true", help="also the built-in world")
    ap.add_argument("--set", action="append", default=[], metavar="REASONER.KEY=VALUE")
    args = ap.parse_args()

    import torch

    torch.set_num_threads(1)
    from linkkb.ontology.generators.family import generate_world
    from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
    from linkkb.reasoners.registry import create

    configs: dict[str, dict] = {}
    for item in args.set:
        key, value = item.split("=", 1)
        name, k = key.split(".", 1)
        try:
            value = json.loads(value)
        except json.JSONDecodeError:
            pass
        configs.setdefault(name, {})[k] = value
    seeds = [int(s) for s in args.worlds.split(",") if s != ""]
    if any(s >= 100 for s in seeds):
        raise SystemExit("dev_worlds.py is for the DEV family (seeds 0-9); quote TEST with benchmarks/worlds.py")
    names = args.reasoners.split(",")
    datasets = [(f"world-{s}", generate_world(s).split(seed=args.seed)) for s in seeds]
    if args.household:
        from linkkb.io.sources import load_dataset

        datasets.append(("household", load_dataset().split(args.seed)))
    ratios: dict[str, list[float]] = {n: [] for n in names}
    for wname, (tr, va, te) in datasets:
        schema = tr.schema
        q, true, _ = missing_one(te)
        cand = candidate_mask(schema, q)
        pb = create("bayes", schema).fit(tr, va, seed=args.seed).predict(q)
        rb = 1.0 / realistic_rank(pb, true, cand)
        nb = -np.log(np.maximum(pb[np.arange(len(true)), true], 1e-12))
        role = schema.value_role[true]
        for n in names:
            t0 = time.perf_counter()
            m = create(n, schema, **configs.get(n, {})).fit(tr, va, seed=args.seed)
            dt = time.perf_counter() - t0
            p = m.predict(q)
            rr = 1.0 / realistic_rank(p, true, cand)
            nll = -np.log(np.maximum(p[np.arange(len(true)), true], 1e-12))
            per_role = sorted((rr[role == r].mean() / max(rb[role == r].mean(), 1e-9), schema.roles[r].name, int((role == r).sum()))
                              for r in np.unique(role))
            ratios[n].append(rr.mean() / rb.mean())
            fi = m.fit_info
            print(f"{wname:9s} {n:11s} ratio {rr.mean() / rb.mean():.3f} mrr {rr.mean():.3f} (bayes {rb.mean():.3f}) "
                  f"nll {nll.mean():.3f} x{nll.mean() / nb.mean():.2f} ece {ece(p, true):.3f} train {dt:5.1f}s "
                  f"steps {fi.get('steps')}/{fi.get('best_step')} {fi.get('stopped', '')} sel {fi.get('selected', '')} "
                  f"worst {' '.join(f'{nm}:{x:.2f}({c})' for x, nm, c in per_role[:3])}", flush=True)
    for n in names:
        if ratios[n]:
            print(f"{n:11s} median {statistics.median(ratios[n]):.3f} min {min(ratios[n]):.3f} over {len(ratios[n])}")


if __name__ == "__main__":
    main()
