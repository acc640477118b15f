"""Report sections on ``auto`` and the product worlds (``benchmarks/auto_select.py``'s JSON)."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from report_common import markdown, section

ROWS = ("lca", "logreg", "link-ar", "link-ae", "link-ae-paper", "blend", "auto")


def _runs(results: Path, generator: str) -> list[dict]:
    return [json.loads(f.read_text()) for f in sorted(results.glob(f"auto-{generator}-test-s*.json"))]


def _alone_files(results: Path) -> list[str]:
    """The one-split records of the worlds auto now cross-validates (``auto_select.alone_rows``)."""
    return [str(f) for f in sorted((results / "auto-one-split").glob("auto-*-test-s*.json"))]


@section("auto-test")
def auto_test(results: Path) -> str:
    """Per world of each construction: MRR / bayes and NLL / bayes of every row, and auto's choice."""
    from auto_select import alone_rows, with_alone

    alone = alone_rows(_alone_files(results))
    rows = []
    for gen in ("family", "products"):
        done = sorted(((w, run, with_alone(gen, w, run["seed"], r, alone)) for run in _runs(results, gen)
                       for w, r in run.get("worlds", {}).items()),
                      key=lambda x: (int(x[0].split("-")[1]), x[1]["seed"]))
        for w, run, r in done:
            b = r["bayes"]
            rows.append([w, f"{run['seed']}", f"{r.get('folds', 1)}", r["choice"]]
                        + [f"{r[n]['mrr'] / b['mrr']:.3f}" if n in r else "skipped" for n in ROWS]
                        + [f"{r[n]['nll'] / b['nll']:.2f}" if n in r else "-" for n in ("link-ar", "blend", "auto")]
                        + [f"{r['auto_s']:.0f}"])
    return markdown(["world", "seed", "folds", "auto chose"] + [f"{n} MRR/bayes" for n in ROWS]
                    + ["link-ar NLL/bayes", "blend NLL/bayes", "auto NLL/bayes", "auto train s"], rows)


@section("auto-test-medians")
def auto_test_medians(results: Path) -> str:
    """Per construction: each row's median over the TEST worlds run (``auto_select.medians``) and
    auto against the best single row, logreg and the paper recipe."""
    from auto_select import medians

    files = [str(f) for gen in ("family", "products") for f in sorted(results.glob(f"auto-{gen}-test-s*.json"))]
    rows = []
    for gen, m in medians(files, _alone_files(results)).items():
        r = m["rows"]
        rows.append([gen, f"{len(m['worlds'])}", ",".join(map(str, m["seeds"]))]
                    + [f"{r[n]['mrr']:.3f}" for n in ROWS] + [f"{r['auto']['nll']:.2f}", f"{r['blend']['nll']:.2f}",
                       f"{m['auto_minus_best']:+.3f} ({m['best_single']})", f"{m['auto_minus_logreg']:+.3f}",
                       f"{-m['auto_below_logreg_worst']:+.3f}", f"{m['auto_ge_paper']} of {m['paper_worlds']}"])
    return markdown(["family", "TEST worlds", "seeds"] + [f"{n} MRR/bayes" for n in ROWS]
                    + ["auto NLL/bayes", "blend NLL/bayes", "auto - best single", "auto - logreg",
                       "auto - logreg, worst world", "auto >= the recipe where auto trained it"], rows)


@section("auto-household-time")
def auto_household_time(results: Path) -> str:
    """Training seconds of link-ar and auto on the household world, one run side by side."""
    f = results / "auto-household-time.json"
    if not f.exists():
        return "(not measured)\n"
    d = json.loads(f.read_text())
    h = d["household"]
    return markdown(["link-ar train s", "auto train s", "auto / link-ar", "auto chose", "load at start"],
                    [[f"{h['link-ar']:.0f}", f"{h['auto']:.0f}", f"{h['ratio']:.2f}", h["auto_choice"],
                      f"{d['load_at_start']:.1f}"]])


def _recipe_alone(results: Path, generator: str) -> tuple[dict[str, float], list[int]]:
    """(world -> the paper recipe trained alone, MRR / bayes; its split seeds): the first family's from
    the few-objects runs (seeds 0-2 averaged), the products' from ``recipe-products-test-s0.json``."""
    name = "few-objects-test-seeds.json" if generator == "family" else "recipe-products-test-s0.json"
    f = results / name
    if not f.exists():
        return {}, []
    run = json.loads(f.read_text())
    seeds = run["seed"] if isinstance(run["seed"], list) else [run["seed"]]
    return ({w: r["link-ae-paper"]["mrr"] / r["bayes"]["mrr"] for w, r in run["worlds"].items()
             if w != "household" and r.get("link-ae-paper", {}).get("status") == "ok"}, seeds)


@section("auto-vs-recipe")
def auto_vs_recipe(results: Path) -> str:
    """Per construction: on how many TEST worlds auto is at or above the paper recipe trained alone
    (both the mean over the recipe's split seeds), the median difference and where the recipe leads."""
    return markdown(["family", "TEST worlds", "split seeds (both)", "auto >= recipe", "median auto - recipe",
                     "worlds where the recipe leads"], _recipe_rows(results))


def _recipe_rows(results: Path) -> list[list[str]]:
    rows = []
    for gen in ("family", "products"):
        recipe, seeds = _recipe_alone(results, gen)
        runs = [json.loads(f.read_text()) for f in sorted(results.glob(f"auto-{gen}-test-s*.json"))]
        auto: dict[str, list[float]] = {}
        for run in runs:
            if run["seed"] in seeds:
                for w, r in run["worlds"].items():
                    auto.setdefault(w, []).append(r["auto"]["mrr"] / r["bayes"]["mrr"])
        both = sorted(set(auto) & set(recipe), key=lambda w: int(w.split("-")[1]))
        if not both:
            continue
        diff = {w: statistics.fmean(auto[w]) - recipe[w] for w in both}
        behind = [f"{w} ({d:+.3f})" for w, d in diff.items() if d < 0]
        rows.append([gen, f"{len(both)}", ",".join(map(str, seeds)), f"{sum(d >= 0 for d in diff.values())} of {len(both)}",
                     f"{statistics.median(diff.values()):+.3f}", ", ".join(behind) or "none"])
    return rows


@section("auto-readme")
def auto_readme(results: Path) -> str:
    """The README's view of ``auto`` on TEST: per construction the medians of the rows a user would
    compare it with, and how often it is at or above the paper recipe trained alone."""
    from auto_select import medians

    files = [str(f) for gen in ("family", "products") for f in sorted(results.glob(f"auto-{gen}-test-s*.json"))]
    recipe = {row[0]: row for row in _recipe_rows(results)}
    rows = []
    for gen, m in medians(files, _alone_files(results)).items():
        r = m["rows"]
        rows.append([gen, f"{len(m['worlds'])} x {len(m['seeds'])}"]
                    + [f"{r[n]['mrr']:.3f} ({r[n]['nll']:.2f})" for n in ("logreg", "link-ar", "link-ae", "blend", "auto")]
                    + [recipe[gen][3] if gen in recipe else "-"])
    return markdown(["worlds", "TEST worlds x split seeds"] + [f"{n} MRR/bayes (NLL/bayes)" for n in
                     ("logreg", "link-ar", "link-ae", "blend", "auto")] + ["auto >= paper recipe alone"], rows)


@section("auto-folds-test")
def auto_folds_test(results: Path) -> str:
    """On the TEST worlds small enough for the default to cross-validate: auto with 3 folds (the records
    in ``docs/results``) against one split (the earlier records, kept in ``docs/results/auto-one-split``),
    matched by world and split seed; each world the mean over its seeds."""
    rows = []
    for gen in ("family", "products"):
        old, new = {}, {}
        for store, folder in ((old, results / "auto-one-split"), (new, results)):
            for f in sorted(folder.glob(f"auto-{gen}-test-s*.json")):
                run = json.loads(f.read_text())
                for w, r in run["worlds"].items():
                    store[(w, run["seed"])] = r
        pairs = [k for k in new if k in old and new[k].get("folds", 1) > 1]
        if not pairs:
            continue
        worlds = sorted({w for w, _ in pairs}, key=lambda w: int(w.split("-")[1]))

        def mean(store: dict, w: str, key: str) -> float:
            return statistics.fmean(store[k]["auto"][key] / store[k]["bayes"][key] for k in pairs if k[0] == w)

        d_mrr = [mean(new, w, "mrr") - mean(old, w, "mrr") for w in worlds]
        d_nll = [mean(new, w, "nll") / mean(old, w, "nll") - 1 for w in worlds]
        rows.append([gen, f"{len(worlds)}", ",".join(map(str, sorted({s for _, s in pairs}))),
                     f"{statistics.median(mean(old, w, 'mrr') for w in worlds):.3f}",
                     f"{statistics.median(mean(new, w, 'mrr') for w in worlds):.3f}",
                     f"{statistics.median(d_mrr):+.3f} ({min(d_mrr):+.3f} to {max(d_mrr):+.3f})",
                     f"{sum(d >= 0 for d in d_mrr)} of {len(worlds)}",
                     f"{statistics.median(mean(old, w, 'nll') for w in worlds):.3f}",
                     f"{statistics.median(mean(new, w, 'nll') for w in worlds):.3f}",
                     f"{sum(d < 0 for d in d_nll)} of {len(worlds)}"])
    if not rows:
        return "(not measured)\n"
    return markdown(["family", "worlds", "split seeds", "one split MRR/bayes", "3 folds MRR/bayes",
                     "folds - one split, median (range)", "folds >= one split", "one split NLL/bayes",
                     "3 folds NLL/bayes", "NLL lower with folds"], rows)
