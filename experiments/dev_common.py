"""Shared runner of the DEV experiments: named variants of registered reasoners on DEV worlds.

A variant is (name, registered reasoner, config overrides); it runs as a subclass of the reasoner
whose defaults include the overrides, so one ``evaluate`` call scores every variant on the same
object-level split (filtered missing-one, realistic rank) beside ``bayes``. Results are written
after every world (JSON) and printed as a table of medians of MRR / bayes and NLL / bayes.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

Variant = tuple[str, str, dict[str, Any]]


def variant_class(name: str, base: str, overrides: dict[str, Any]) -> type:
    """A subclass of registered reasoner ``base`` named ``name`` whose defaults carry ``overrides``."""
    from linkkb.reasoners.registry import get_reasoner

    parent = get_reasoner(base)
    defaults = {**parent.default_config(), **overrides}
    return type(name.replace("-", "_"), (parent,), {"name": name, "default_config": classmethod(lambda cls: dict(defaults))})


def targets(worlds: list[int], household: bool, shape: dict[str, Any] | None = None) -> list[tuple[str, Any]]:
    """(name, dataset or None for the built-in household world) for each DEV world seed; ``shape``
    fixes shape parameters of every world (``generate_world(seed, **shape)``)."""
    from linkkb.ontology.generators.family import generate_world

    out = [(f"world-{s}", generate_world(s, **(shape or {})).dataset()) for s in worlds]
    return out + ([("household", None)] if household else [])


def run(variants: list[Variant], worlds: list[int], seeds: list[int], household: bool, out: Path,
        shape: dict[str, Any] | None = None) -> dict:
    """world -> variant -> {seed: {mrr, nll, train_s}}; bayes included. Writes ``out`` (JSON) as it goes;
    an ``out`` that exists is extended (worlds and variants it lacks), so a long question runs in parts."""
    from linkkb.reasoners.evaluation import evaluate

    results: dict[str, Any] = {"variants": [], "seeds": seeds, "worlds": {}}
    if out.exists():                                  # a later run adds worlds, or variants on earlier worlds
        results = json.loads(out.read_text())
        if results["seeds"] != seeds:
            raise SystemExit(f"{out} has seeds {results['seeds']}, not {seeds}")
    results["variants"] += [[n, b, o] for n, b, o in variants if n not in [v[0] for v in results["variants"]]]
    for wname, data in targets(worlds, household, shape):
        have = results["worlds"].get(wname, {})
        todo = [v for v in variants if v[0] not in have]
        if not todo:
            continue
        t0 = time.perf_counter()
        res = evaluate([variant_class(*v) for v in todo] + ([] if "bayes" in have else ["bayes"]), seeds=seeds,
                       data=data, threads=1)
        per: dict[str, Any] = {}
        for r in res.reasoners:
            if not r.ok:
                per[r.name] = {"status": r.status, "error": r.error}
                continue
            per[r.name] = {str(run.seed): {"mrr": run.tasks["missing-one"].overall["mrr"],
                                           "nll": run.tasks["missing-one"].overall["nll"],
                                           "train_s": run.train_seconds} for run in r.runs}
        results["worlds"][wname] = {**have, **per}
        out.write_text(json.dumps(results, indent=1))
        print(f"{wname}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    return results


def table(results: dict) -> str:
    """Per variant: median over worlds (seed-averaged) of MRR / bayes and NLL / bayes, the household
    ratios apart, and the mean training seconds."""
    names = [v[0] for v in results["variants"]]
    worlds = [w for w in results["worlds"] if w != "household"]

    def ratio(w: str, n: str, key: str) -> float:
        m, b = results["worlds"][w].get(n, {}), results["worlds"][w]["bayes"]
        seeds = [s for s in m if s in b and isinstance(m[s], dict)]
        return statistics.mean(m[s][key] / b[s][key] for s in seeds) if seeds else float("nan")

    def med(xs: list[float]) -> str:
        xs = [x for x in xs if x == x]
        return f"{statistics.median(xs):.3f}" if xs else "-"

    head = ["variant"] + [w.replace("world-", "w") for w in worlds] + ["median MRR/b", "median NLL/b", "hh MRR/b",
                                                                     "hh NLL/b", "mean train s"]
    rows = [head]
    for n in names:
        mrr = [ratio(w, n, "mrr") for w in worlds]
        nll = [ratio(w, n, "nll") for w in worlds]
        hh = "household" in results["worlds"]
        secs = [v["train_s"] for w in results["worlds"] for v in results["worlds"][w].get(n, {}).values()
                if isinstance(v, dict)]
        rows.append([n] + [f"{x:.3f}" if x == x else "-" for x in mrr] + [med(mrr), med(nll),
                     med([ratio('household', n, 'mrr')]) if hh else "-", med([ratio('household', n, 'nll')]) if hh else "-",
                     f"{statistics.mean(secs):.0f}" if secs else "-"])
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(wd) for c, wd in zip(r, widths)) for r in rows)


def dev_main(script: str, variants: list[Variant], worlds: str, out: str, seeds: str = "0",
             household: bool = True, shape: dict[str, Any] | None = None) -> None:
    """The command line of one DEV question over ``variants``: ``--worlds``, ``--seeds``, ``--variants``
    (a subset), ``--out`` (the JSON and the printed table beside it), and ``--no-household`` where the
    household world joins (``household``); ``shape`` redraws the worlds with those shape parameters."""
    import argparse

    ap = argparse.ArgumentParser(description=f"experiments/{script}")
    ap.add_argument("--worlds", default=worlds)
    ap.add_argument("--seeds", default=seeds)
    if household:
        ap.add_argument("--no-household", action="store_true")
    ap.add_argument("--variants", default=None, help="comma-separated subset of the variants")
    ap.add_argument("--out", default=out)
    a = ap.parse_args()
    chosen = [v for v in variants if a.variants is None or v[0] in a.variants.split(",")]
    with_household = household and not a.no_household
    res = run(chosen, [int(s) for s in a.worlds.split(",")], [int(s) for s in a.seeds.split(",")], with_household,
              Path(a.out + ".json"), shape=shape)
    command = (f"experiments/{script} --worlds {a.worlds} --seeds {a.seeds}"
               + (f" --variants {a.variants}" if a.variants else "") + (" --no-household" if household and not with_household else ""))
    text = f"last command: {command}" + (f"  (worlds redrawn with {shape})" if shape else "") + "\n" + table(res)
    print(text)
    Path(a.out + ".txt").write_text(text + "\n")


class TestSplit:
    """One world's split at ``seed`` with its filtered missing-one test queries, scored as
    ``benchmarks/auto_select.py`` scores them (MRR, NLL); ``bayes`` is the exact posterior's score."""

    def __init__(self, world: Any, seed: int) -> None:
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
        from linkkb.reasoners.bayes import Bayes
        from linkkb.reasoners.metrics import candidate_mask, filtered_mask_fast, missing_one

        self.world = world
        self.train, self.valid, test = world.split(seed)
        self.batch, self.true, _ = missing_one(test)
        self.filt = filtered_mask_fast(self.batch, self.true, candidate_mask(world.schema, self.batch),
                                       [self.train, self.valid, test])
        self.bayes = self.score(Bayes(world.schema))

    def score(self, model: Any) -> dict[str, float]:
        from auto_select import score

        return score(model.predict(self.batch), self.batch, self.true, self.world.schema, self.filt)


def both_constructions_main(script: str, run_world: Any, table: Any, out: str) -> None:
    """The command line of a DEV question asked of both constructions of worlds: ``--worlds``,
    ``--seed``, ``--generators``, ``--out``; ``run_world(world, seed)`` gives one world's results,
    kept in ``out``.json after every world (a rerun adds only the worlds it lacks), and
    ``table(results)`` is printed and written to ``out``.txt."""
    import argparse

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    from linkkb.reasoners.evaluation import parse_seeds
    from worlds import make_world

    ap = argparse.ArgumentParser(description=f"experiments/{script}")
    ap.add_argument("--worlds", default="0-4")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--generators", default="family,products")
    ap.add_argument("--out", default=out)
    a = ap.parse_args()
    path = Path(a.out + ".json")
    res = json.loads(path.read_text()) if path.exists() else {"seed": a.seed, "worlds": {}}
    for gen in a.generators.split(","):
        for s in parse_seeds(a.worlds):
            world = make_world(gen, s, False)
            if world.name in res["worlds"]:
                continue
            t0 = time.perf_counter()
            res["worlds"][world.name] = {"generator": gen, **run_world(world, a.seed)}
            path.write_text(json.dumps(res, indent=1))
            print(f"{world.name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    text = (f"last command: experiments/{script} --generators {a.generators} --worlds {a.worlds} --seed {a.seed}\n"
            + table(res))
    print(text)
    Path(a.out + ".txt").write_text(text + "\n")
