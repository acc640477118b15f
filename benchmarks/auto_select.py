"""``auto`` against the candidates it chooses among, on both constructions of generated worlds.

Per world and split seed, ``auto`` is trained once; every row of its validation table (``lca``,
``logreg`` as the networks' expert, ``link-ar`` and ``link-ae`` with their default experts, the paper
recipe ``link-ae-paper``, the per-role ``blend``) is the model it fitted, and each answers the test
split: missing-one, filtered setting, realistic rank; MRR and NLL as ratios to the exact posterior
(``bayes``). ``auto`` itself is the row it chose. A candidate's row is that candidate as trained
alone (the networks are trained without experts and mixed with the shared expert fits by the
defaults' own rule), so the comparison costs one training per world instead of six.
Where auto takes folds (a small world), its candidates are fold-averaged; ``--merge --alone``
then takes each candidate's row from a one-split run of the same world and seed.

    .venv/bin/python benchmarks/auto_select.py --generator products --family test --worlds 100-104 \\
        --seed 0 --json docs/results/auto-products-test-s0.json
    .venv/bin/python benchmarks/auto_select.py --merge docs/results/auto-*-test-s*.json \\
        --alone docs/results/auto-one-split/*.json   # the tables
    .venv/bin/python benchmarks/auto_select.py --household --seed 0   # training time: auto / link-ar

DEV (seeds 0-9 of each construction) is for choosing; TEST (seeds 100-119) for quoting.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROWS = ("lca", "logreg", "link-ar", "link-ae", "link-ae-paper", "blend", "auto")


def score(probs: np.ndarray, batch: Any, true: np.ndarray, schema: Any, filt: np.ndarray) -> dict[str, float]:
    from linkkb.reasoners.metrics import realistic_rank

    ranks = realistic_rank(probs, true, filt)
    p = probs[np.arange(len(true)), true]
    return {"mrr": float(np.mean(1.0 / ranks)), "nll": float(-np.log(np.maximum(p, 1e-12)).mean())}


def run_world(world: Any, seed: int, threads: int, budget: float, folds: int | None = None) -> dict[str, Any]:
    """Every row's test metrics (and bayes) for one world and split seed."""
    import torch

    from linkkb.reasoners import blend
    from linkkb.reasoners.auto import Auto
    from linkkb.reasoners.bayes import Bayes
    from linkkb.reasoners.metrics import candidate_mask, filtered_mask_fast, missing_one

    torch.set_num_threads(threads)
    tr, va, te = world.split(seed)
    batch, true, _ = missing_one(te)
    filt = filtered_mask_fast(batch, true, candidate_mask(world.schema, batch), [tr, va, te])
    t0 = time.perf_counter()
    auto = Auto(world.schema, threads=threads, budget=budget, **({} if folds is None else {"folds": folds})
                ).fit(tr, va, seed=seed)
    out: dict[str, Any] = {"auto_s": time.perf_counter() - t0, "choice": auto.fit_info["choice"],
                           "folds": auto.fit_info["folds"], "validation": auto.fit_info["validation"], "fit_seconds": auto.fit_info["fit_seconds"],
                           "skipped": auto.fit_info["skipped"], "observations": len(world.observations),
                           "objects": world.shape.n_objects}
    answers: dict[str, np.ndarray] = {}
    for name, (members, w) in auto.rows.items():
        answers[name] = blend.apply([m.predict(batch) for m in members], batch.target, w)
        out[name] = score(answers[name], batch, true, world.schema, filt)
    out["auto"] = score(auto.predict(batch), batch, true, world.schema, filt)
    out["bayes"] = score(Bayes(world.schema).predict(batch), batch, true, world.schema, filt)
    return out


def household_times(seed: int, threads: int) -> dict[str, float]:
    """Training seconds of link-ar and of auto on the household world's training split, side by side."""
    import torch

    from linkkb.ontology import Dataset, load_schema
    from linkkb.ontology.generators.household import load_observations
    from linkkb.reasoners.registry import create

    torch.set_num_threads(threads)
    schema = load_schema("link")
    tr, va, _ = Dataset.from_observations(schema, load_observations(), name="household").split(seed)
    out = {}
    for name, cfg in (("link-ar", {"threads": threads}), ("auto", {"threads": threads})):
        t0 = time.perf_counter()
        m = create(name, schema, **cfg).fit(tr, va, seed=seed)
        out[name] = time.perf_counter() - t0
        if name == "auto":
            out["auto_choice"] = m.fit_info["choice"]
            out["auto_fit_seconds"] = m.fit_info["fit_seconds"]
    out["ratio"] = out["auto"] / out["link-ar"]
    return out


CANDIDATE_ROWS = ROWS[:5]


def alone_rows(files: list[str]) -> dict[tuple[str, str, int], dict[str, Any]]:
    """(generator, world, seed) -> the candidate rows of a one-split record. Where auto took folds, its
    candidate rows are fold-averaged candidates; a candidate trained alone, as a user trains it, is
    the one-split run's row, so the tables take those rows from these records."""
    out = {}
    for f in files:
        run = json.loads(Path(f).read_text())
        for w, res in run["worlds"].items():
            out[(run["generator"], w, run["seed"])] = {k: res[k] for k in CANDIDATE_ROWS if k in res}
    return out


def with_alone(gen: str, w: str, seed: int, res: dict[str, Any], alone: dict) -> dict[str, Any]:
    """``res`` with its candidate rows from the one-split record of the same world and seed, if any."""
    if res.get("folds", 1) > 1 and (gen, w, seed) in alone:
        return {**{k: v for k, v in res.items() if k not in CANDIDATE_ROWS}, **alone[(gen, w, seed)]}
    return res


def medians(files: list[str], alone_files: list[str] = ()) -> dict[str, dict[str, Any]]:
    """Per construction: the worlds and seeds run, and per row the median over worlds (each world the
    mean over its seeds) of MRR/bayes and NLL/bayes, the lowest MRR/bayes and how many worlds it ran
    on; auto against the best single row, logreg and the paper recipe; auto's choices. A run where
    auto took folds takes its candidate rows from ``alone_files`` (:func:`alone_rows`)."""
    runs = [json.loads(Path(f).read_text()) for f in files]
    alone = alone_rows(list(alone_files))
    out: dict[str, dict[str, Any]] = {}
    for gen in sorted({r["generator"] for r in runs}):
        per_world: dict[str, list[dict]] = {}
        for r in runs:
            if r["generator"] == gen:
                for w, res in r["worlds"].items():
                    per_world.setdefault(w, []).append(with_alone(gen, w, r["seed"], res, alone))

        def mean(w: str, row: str, key: str) -> float:
            vals = [res[row][key] / res["bayes"][key] for res in per_world[w] if row in res]
            return statistics.fmean(vals) if vals else float("nan")

        def med(xs: list[float]) -> float:        # over the worlds where the row ran (a skip is no number)
            xs = [x for x in xs if x == x]
            return statistics.median(xs) if xs else float("nan")

        worlds = sorted(per_world, key=lambda w: int(w.split("-")[1]))
        rows = {}
        for row in ROWS:
            mrr = [mean(w, row, "mrr") for w in worlds]
            nll = [mean(w, row, "nll") for w in worlds]
            rows[row] = {"mrr": med(mrr), "min": min((x for x in mrr if x == x), default=float("nan")),
                         "nll": med(nll), "worlds": sum(x == x for x in mrr)}
        single = {row: rows[row]["mrr"] for row in CANDIDATE_ROWS}
        best = max(single, key=lambda k: single[k] if single[k] == single[k] else -1.0)
        auto = [mean(w, "auto", "mrr") for w in worlds]
        paper = [mean(w, "link-ae-paper", "mrr") for w in worlds]
        lr = [mean(w, "logreg", "mrr") for w in worlds]
        choices = [res["choice"] for w in worlds for res in per_world[w]]
        out[gen] = {"worlds": worlds, "seeds": sorted({r["seed"] for r in runs if r["generator"] == gen}),
                    "runs": sum(len(per_world[w]) for w in worlds), "rows": rows, "best_single": best,
                    "auto_minus_best": rows["auto"]["mrr"] - single[best],
                    "auto_minus_logreg": rows["auto"]["mrr"] - rows["logreg"]["mrr"],
                    "auto_below_logreg_worst": max((b - a for a, b in zip(auto, lr)), default=float("nan")),
                    "auto_ge_paper": sum(a >= p for a, p in zip(auto, paper) if p == p),
                    "paper_worlds": sum(p == p for p in paper),
                    "choices": {c: choices.count(c) for c in sorted(set(choices))}}
    return out


def summary(files: list[str], alone_files: list[str] = ()) -> str:
    """:func:`medians` as text tables, one per construction."""
    from linkkb.ontology.text import table

    parts = []
    for gen, m in medians(files, alone_files).items():
        rows = [[row, f"{r['mrr']:.3f}", f"{r['min']:.3f}", f"{r['nll']:.3f}", r["worlds"]] for row, r in m["rows"].items()]
        head = (f"{gen}: {len(m['worlds'])} TEST worlds ({', '.join(m['worlds'])}), split seeds {m['seeds']} "
                f"({m['runs']} runs); missing-one, filtered, realistic rank; each world the mean over its seeds")
        parts.append(head + "\n" + table(rows, ["row", "median MRR/bayes", "min", "median NLL/bayes", "worlds"])
                     + f"\nauto - best single ({m['best_single']}): {m['auto_minus_best']:+.3f} median MRR/bayes"
                     + f"\nauto - logreg: {m['auto_minus_logreg']:+.3f} median, {-m['auto_below_logreg_worst']:+.3f} on the worst world; "
                       f"auto >= link-ae-paper on {m['auto_ge_paper']} of {m['paper_worlds']} worlds"
                     + "\nchoices: " + ", ".join(f"{c} {n}" for c, n in m["choices"].items()))
    return "\n\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--generator", default="products", choices=["family", "products"])
    ap.add_argument("--family", default="dev", choices=["dev", "test"])
    ap.add_argument("--worlds", default=None, metavar="SEEDS", help="world seeds, e.g. 100-104 (default: the family's)")
    ap.add_argument("--seed", type=int, default=0, help="split and training seed")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--budget", type=float, default=3.0, help="auto's budget, a multiple of link-ar's time")
    ap.add_argument("--folds", type=int, default=None, help="auto's folds by object (default: auto's own rule)")
    ap.add_argument("--household", action="store_true", help="only the training times on the household world")
    ap.add_argument("--merge", nargs="+", default=None, metavar="JSON", help="print the tables of earlier runs")
    ap.add_argument("--alone", nargs="*", default=[], metavar="JSON",
                    help="with --merge: one-split runs whose candidate rows replace those of runs that took folds")
    ap.add_argument("--json", default=None)
    ap.add_argument("--out", default=None, help="also write the printed tables to this file")
    args = ap.parse_args(argv)
    if args.merge:
        text = summary(args.merge, args.alone)
        print(text)
        if args.out:
            Path(args.out).write_text(text + "\n")
        return 0
    from worlds import generator_seeds, make_world     # benchmarks/worlds.py (the script folder is on sys.path)

    load = os.getloadavg()[0]
    head = {"generator": args.generator, "family": args.family, "seed": args.seed, "threads": args.threads,
            "budget": args.budget, "folds": args.folds, "load_at_start": load, "cpus": os.cpu_count(),
            "command": " ".join(["auto_select.py"] + (argv if argv is not None else sys.argv[1:]))}
    if args.household:
        res = {**head, "household": household_times(args.seed, args.threads)}
        print(json.dumps(res["household"], indent=1))
    else:
        from linkkb.reasoners.evaluation import parse_seeds

        seeds = parse_seeds(args.worlds) if args.worlds else list(generator_seeds(args.generator, args.family))
        res = {**head, "worlds": {}}
        for s in seeds:
            world = make_world(args.generator, s, False)
            r = run_world(world, args.seed, args.threads, args.budget, args.folds)
            res["worlds"][world.name] = r
            print(f"{world.name}: choice {r['choice']}, auto {r['auto_s']:.0f} s; MRR/bayes "
                  + ", ".join(f"{k} {r[k]['mrr'] / r['bayes']['mrr']:.3f}" for k in ROWS if k in r), flush=True)
            if args.json:                                  # after every world: an interrupted run keeps them
                Path(args.json).write_text(json.dumps(res, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    raise SystemExit(main())
