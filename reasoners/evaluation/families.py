"""Evaluation over a family of generated worlds: run every reasoner on each world (and the household
world), a learning curve over the number of training objects, and the tables that summarise them as
ratios to the exact posterior (``bayes``). ``benchmarks/worlds.py`` is its command line; the tests and
``benchmarks/report.py`` read results through the same functions.
"""

from __future__ import annotations

import json
import math
import statistics
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

if TYPE_CHECKING:
    from linkkb.ontology import Dataset
    from linkkb.ontology.generators.family import World

def median(xs: list[float]) -> float:
    """The median of the numbers that are not NaN (NaN when none is)."""
    xs = [x for x in xs if not math.isnan(x)]
    return statistics.median(xs) if xs else float("nan")


def fmt(x: float, spec: str = ".3f") -> str:
    """``x`` formatted, "-" for None or NaN."""
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def metrics_of(res: Any, task: str = "missing-one") -> dict[str, dict[str, Any]]:
    """reasoner -> {mrr, nll, ece, train_s, status, per_k} for one evaluate() result (one seed)."""
    out: dict[str, dict[str, Any]] = {}
    for r in res.reasoners:
        if not r.ok:
            out[r.name] = {"status": r.status, "error": r.error}
            continue
        run = r.runs[0]
        d = {"status": "ok", "train_s": run.train_seconds}
        score = run.tasks.get(task)
        if score is not None:
            d.update({k: score.overall[k] for k in ("mrr", "nll", "ece", "n")})
        if "known-k" in run.tasks:
            d["per_k"] = {int(k): m["mrr"] for k, m in run.tasks["known-k"].per_k.items()}
        out[r.name] = d
    return out


def run_family(worlds: Sequence[World], reasoners: list[str], seed: int, configs: dict, threads: int, known_k: bool,
               household: bool, bar: Any) -> dict[str, dict[str, dict[str, Any]]]:
    """world name -> reasoner -> metrics; the household world under ``household``."""
    from linkkb.reasoners.evaluation import evaluate

    names = reasoners + ["bayes"]
    task = "missing-one,known-k" if known_k else "missing-one"
    out = {}
    targets = [(w.name, w.dataset(), w) for w in worlds]
    if household:
        targets.append(("household", None, None))
    for name, data, world in targets:
        bar.set_description(name)
        info = {}
        if world is not None:
            info = {"observations": len(world.observations), "objects": world.shape.n_objects,
                    "objects_per_class": world.shape.objects_per_class,
                    "roles": len(world.roles), "values": world.schema.n_values}
        res = evaluate(names, task=task, seeds=[seed], data=data, configs=configs, threads=threads,
                       k_max=10, samples_per_k=200, on_run=lambda n, s: bar.update(1))
        skipped = sum(1 for r in res.reasoners if not r.ok)
        bar.update(skipped)
        out[name] = {"_info": info, **metrics_of(res)}
    return out


def run_curve(worlds: Sequence[World], reasoners: list[str], sizes: list[int], seed: int, configs: dict, threads: int,
              bar: Any) -> dict[str, dict[int, dict[str, dict[str, Any]]]]:
    """world -> N training objects -> reasoner -> metrics, on one fixed test split per world; the
    N training objects are nested subsets (seeded), the validation objects scale with N (15/70)."""
    from linkkb.reasoners.evaluation import evaluate

    names = reasoners + ["bayes"]
    out: dict = {}
    for w in worlds:
        out[w.name] = {}
        for n, splits in curve_splits(w, sizes, seed).items():
            if splits is None:
                bar.update(len(names))
                continue
            bar.set_description(f"{w.name} N={n}")
            train, valid, te = splits
            res = evaluate(names, seeds=[seed], train=train, valid=valid, test=te, configs=configs,
                           threads=threads, on_run=lambda n_, s: bar.update(1))
            bar.update(sum(1 for r in res.reasoners if not r.ok))
            out[w.name][n] = metrics_of(res)
    return out


def curve_splits(world: World, sizes: list[int], seed: int) -> dict[int, tuple[Dataset, Dataset, Dataset] | None]:
    """N -> the learning curve's (train, valid, test) with N training objects (None where the world
    has fewer): nested seeded subsets of the world's split, validation objects scaled with N (15/70),
    the test split fixed."""
    tr, va, te = world.split(seed)
    rng = np.random.default_rng([seed, 0xC0])
    t_obj = rng.permutation(sorted(set(tr.object_ids.tolist())))
    v_obj = rng.permutation(sorted(set(va.object_ids.tolist())))
    out: dict = {}
    for n in sizes:
        if n > len(t_obj):
            out[n] = None
            continue
        keep_t = set(t_obj[:n].tolist())
        keep_v = set(v_obj[:max(3, round(n * 15 / 70))].tolist())
        out[n] = (tr.subset(np.flatnonzero([o in keep_t for o in tr.object_ids]), "train"),
                  va.subset(np.flatnonzero([o in keep_v for o in va.object_ids]), "valid"), te)
    return out


def curve_worlds(family: str, count: int, quick: bool) -> list[World]:
    """The first ``count`` worlds of the family, redrawn with enough objects for 300 training
    objects (about 460 in all, 4 situated instances each; the network is the seed's own)."""
    from linkkb.ontology.generators.family import draw_shape, family_seeds, generate_world

    out = []
    for s in family_seeds(family)[:count]:
        nc = draw_shape(s).n_classes
        if quick:
            out.append(generate_world(s, objects_per_class=max(3, math.ceil(60 / nc)), instances_per_object=3))
        else:
            out.append(generate_world(s, objects_per_class=math.ceil(460 / nc), instances_per_object=4))
    return out


# ---- tables ------------------------------------------------------------------------------------------

def ratio(m: dict, ref: dict, key: str = "mrr") -> float:
    """``m[key] / ref[key]`` for two reasoners' metrics on one world (NaN unless both are ok)."""
    if m.get("status") != "ok" or ref.get("status") != "ok" or key not in m:
        return float("nan")
    return m[key] / ref[key] if ref[key] > 0 else float("nan")


def family_tables(results: dict, reasoners: list[str]) -> str:
    """The per-world table of MRR / bayes and the per-reasoner summary over the family."""
    from linkkb.ontology.text import table

    worlds = [w for w in results if w != "household"]
    rows = []
    for w in worlds + (["household"] if "household" in results else []):
        r = results[w]
        info = r.get("_info", {})
        cells = []
        for n in reasoners:
            m = r.get(n, {})
            cells.append(fmt(ratio(m, r["bayes"])) if m.get("status") == "ok" else m.get("status", "-"))
        rows.append([w, info.get("observations", ""), info.get("objects", ""), info.get("objects_per_class", ""),
                     info.get("roles", ""), fmt(r["bayes"].get("mrr", float("nan")))] + cells)
    per_world = ("missing-one MRR / bayes MRR per world (filtered, realistic rank; one split and training seed; "
                 "obj/cls: objects per class, 70% of them train)\n"
                 + table(rows, ["world", "obs", "objects", "obj/cls", "roles", "bayes MRR"] + reasoners))
    summary = []
    for n in reasoners + ["bayes"]:
        ok = [w for w in worlds if results[w].get(n, {}).get("status") == "ok"]
        rat = [ratio(results[w][n], results[w]["bayes"]) for w in ok]
        nll = [results[w][n]["nll"] for w in ok]
        nll_r = [ratio(results[w][n], results[w]["bayes"], "nll") for w in ok]
        ece = [results[w][n]["ece"] for w in ok]
        secs = [results[w][n]["train_s"] for w in ok]
        hh = results.get("household", {})
        summary.append([n, f"{len(ok)}/{len(worlds)}", fmt(median(rat)), fmt(min(rat) if rat else float("nan")),
                        fmt(median(nll)), fmt(median(nll_r)), fmt(100 * median(ece), ".1f"),
                        fmt(median(secs), ".1f"), fmt(max(secs) if secs else float("nan"), ".1f"),
                        fmt(ratio(hh.get(n, {}), hh.get("bayes", {}))) if hh else "-"])
    head = ["reasoner", "worlds", "median MRR/bayes", "min", "median NLL", "median NLL/bayes", "median ECE %",
            "median train s", "max train s", "household MRR/bayes"]
    return (per_world + "\n\nper reasoner over the family (medians over worlds; the household world apart)\n"
            + table(summary, head))


BANDS = ((1, 3), (4, 8), (9, 20))        # objects per class


def data_table(results: dict, reasoners: list[str]) -> str:
    """Median MRR/bayes of the worlds grouped by objects per class: how much of the gap is data."""
    from linkkb.ontology.text import table

    worlds = [w for w in results if w != "household" and "objects_per_class" in results[w].get("_info", {})]
    if not worlds:
        return ""
    rows = []
    for lo, hi in BANDS:
        band = [w for w in worlds if lo <= results[w]["_info"]["objects_per_class"] <= hi]
        if band:
            rows.append([f"{lo}-{hi}", len(band)] + [fmt(median([ratio(results[w].get(n, {}), results[w]["bayes"])
                                                                 for w in band])) for n in reasoners])
    return ("median MRR / bayes by objects per class (the ceiling knows the tables; a reasoner learns them "
            "from the 70% of a class's objects that train)\n" + table(rows, ["obj/cls", "worlds"] + reasoners))


def logreg_check(results: dict, reasoners: list[str]) -> str:
    """Worlds where a reasoner's MRR is below logreg's (the simple bar every learned reasoner must clear)."""
    worlds = [w for w in results if w != "household"]
    if "logreg" not in reasoners or not any(results[w].get("logreg", {}).get("status") == "ok" for w in worlds):
        return ""
    lines = ["below logreg (missing-one MRR):"]
    for n in reasoners:
        if n == "logreg":
            continue
        below = [w for w in worlds if results[w].get(n, {}).get("status") == "ok"
                 and results[w]["logreg"].get("status") == "ok" and results[w][n]["mrr"] < results[w]["logreg"]["mrr"]]
        lines.append(f"  {n}: {len(below)} of {len(worlds)} worlds" + (f" ({', '.join(below)})" if below else ""))
    return "\n".join(lines)


RECIPES = {"link-ae": "link-ae-paper", "link-ar": "link-ar-paper"}


def recipe_of(net: str, reasoners: list[str]) -> str | None:
    """The recipe a network is held to: its own, else the public code's (link-ae-paper), else none."""
    for r in (RECIPES[net], "link-ae-paper"):
        if r in reasoners:
            return r
    return None


def recipe_check(results: dict, reasoners: list[str]) -> str:
    """Each network against its paper recipe (link-ar against link-ae-paper when its own recipe did not
    run), world by world: on how many worlds its MRR is at least the recipe's, and by how much it
    falls short where it does not."""
    worlds = [w for w in results if w != "household"] + (["household"] if "household" in results else [])
    lines = []
    for net in RECIPES:
        recipe = recipe_of(net, reasoners)
        if net not in reasoners or recipe is None:
            continue
        both = [w for w in worlds if results[w].get(net, {}).get("status") == "ok"
                and results[w].get(recipe, {}).get("status") == "ok"]
        gaps = {w: results[w][net]["mrr"] - results[w][recipe]["mrr"] for w in both}
        short = [(w, d) for w, d in gaps.items() if d < 0]
        diffs = [d for w, d in gaps.items() if w != "household"]
        lines.append(f"  {net} >= {recipe}: {len(both) - len(short)} of {len(both)} worlds; median difference "
                     f"{fmt(median(diffs), '+.3f')} MRR"
                     + (" (short: " + ", ".join(f"{w} {d:+.3f}" for w, d in short) + ")" if short else ""))
    return "against the paper recipe (missing-one MRR, household included):\n" + "\n".join(lines) if lines else ""


def known_k_table(results: dict, reasoners: list[str]) -> str:
    """Known-k MRR per k (median over worlds), and link-ar against link-ae paired by world."""
    from linkkb.ontology.text import table

    worlds = [w for w in results if w != "household"]
    ks = sorted({k for w in worlds for n in reasoners + ["bayes"] for k in results[w].get(n, {}).get("per_k", {})})
    if not ks:
        return ""
    rows = []
    for n in reasoners + ["bayes"]:
        rows.append([n] + [fmt(100 * median([results[w][n]["per_k"].get(k, float("nan")) for w in worlds
                                             if "per_k" in results[w].get(n, {})]), ".1f") for k in ks])
    text = ("known-k: MRR (%) per k, median over worlds (novel relations, filtered, up to 200 samples per k)\n"
            + table(rows, ["reasoner"] + [f"k={k}" for k in ks]))
    if "link-ae" in reasoners and "link-ar" in reasoners:
        ae = {k: median([results[w]["link-ae"]["per_k"].get(k, float("nan")) for w in worlds
                          if "per_k" in results[w].get("link-ae", {})]) for k in ks}
        ar = {k: median([results[w]["link-ar"]["per_k"].get(k, float("nan")) for w in worlds
                          if "per_k" in results[w].get("link-ar", {})]) for k in ks}
        worse = [k for k in ks if k >= 3 and ar[k] < ae[k]]
        text += ("\nlink-ar >= link-ae (median) at every k >= 3" if not worse else
                 f"\nlink-ar < link-ae (median) at k = {', '.join(map(str, worse))}")
        text += "\n\n" + paired_k_table(results, worlds, ks)
    return text


def paired_k_table(results: dict, worlds: list[str], ks: list[int], draws: int = 2000) -> str:
    """link-ar minus link-ae per world and k: the median difference over worlds, a 90% bootstrap
    interval of that median (worlds resampled; seeded), and on how many worlds link-ar is not below.
    The difference of two medians above is not a paired comparison; this is."""
    import numpy as np

    from linkkb.ontology.text import table

    both = [w for w in worlds if "per_k" in results[w].get("link-ae", {}) and "per_k" in results[w].get("link-ar", {})]
    rng = np.random.default_rng(0)
    rows = []
    for k in ks:
        d = np.array([results[w]["link-ar"]["per_k"][k] - results[w]["link-ae"]["per_k"][k] for w in both
                      if k in results[w]["link-ar"]["per_k"] and k in results[w]["link-ae"]["per_k"]])
        d = d[np.isfinite(d)]                    # a world with no novel relation of k knowns has no MRR there
        if not len(d):
            continue
        boot = np.median(d[rng.integers(0, len(d), (draws, len(d)))], axis=1)
        rows.append([f"k={k}", fmt(100 * float(np.median(d)), "+.1f"),
                     f"[{100 * np.quantile(boot, 0.05):+.1f}, {100 * np.quantile(boot, 0.95):+.1f}]",
                     f"{int((d >= 0).sum())} of {len(d)}"])
    return ("link-ar - link-ae on known-k, paired by world (MRR points; bootstrap over worlds)\n"
            + table(rows, ["k", "median difference", "90% interval", "worlds link-ar >= link-ae"]))


def curve_table(curve: dict, reasoners: list[str], sizes: list[int]) -> str:
    """Two tables by number of training objects: MRR / bayes and NLL / bayes (means over the worlds)."""
    from linkkb.ontology.text import table

    names = ", ".join(curve)
    parts = []
    for key, what in (("mrr", "MRR"), ("nll", "NLL")):
        rows = []
        for n in reasoners + ["bayes"]:
            cells = []
            for size in sizes:
                vals = [ratio(curve[w][size][n], curve[w][size]["bayes"], key) if n != "bayes"
                        else curve[w][size]["bayes"].get(key, float("nan"))
                        for w in curve if size in curve[w] and curve[w][size].get(n, {}).get("status") == "ok"]
                cells.append(fmt(float(np.mean(vals))) if vals else "-")
            rows.append([n if n != "bayes" else f"bayes {what}"] + cells)
        parts.append(f"learning curve: missing-one {what} / bayes by number of training objects (mean over {names}; "
                     f"fixed test split; bayes row: its {what})\n" + table(rows, ["reasoner"] + [f"N={s}" for s in sizes]))
    return "\n\n".join(parts)


def merge(files: list[str]) -> tuple[dict[str, Any], list[str], int]:
    """Family results of several ``--json`` runs (chunks of worlds, or other reasoners on the same
    worlds) as one: world -> reasoner -> metrics. Runs must share the split seed and agree on bayes
    (the exact posterior), so that their rows are comparable; later files add reasoners or worlds,
    and their metrics replace an earlier file's for the same reasoner and world (keys a later run did
    not measure, such as known-k, are kept). Returns (results, reasoners, the shared seed)."""
    from linkkb.ontology.generators.family import world_from_schema_name

    worlds: dict[str, dict[str, Any]] = {}
    reasoners: list[str] = []
    seed = None
    for f in files:
        d = json.loads(Path(f).read_text())
        if seed is not None and d["seed"] != seed:
            raise SystemExit(f"{f}: split seed {d['seed']}, the others {seed}: not comparable")
        seed = d["seed"]
        reasoners += [r for r in d["reasoners"] if r not in reasoners]
        for w, res in d.get("worlds", {}).items():
            have = worlds.setdefault(w, {})
            for n, m in res.items():
                if "per_k" in m:
                    m = {**m, "per_k": {int(k): v for k, v in m["per_k"].items()}}
                if n == "bayes" and "bayes" in have and abs(have["bayes"].get("mrr", 0) - m.get("mrr", 0)) > 1e-9:
                    raise SystemExit(f"{f}: bayes differs on {w}: the runs are not of the same data")
                if n == "_info":
                    world = world_from_schema_name(w)
                    if world is not None:
                        m = {**m, "objects": world.shape.n_objects, "objects_per_class": world.shape.objects_per_class}
                have[n] = {**have.get(n, {}), **m} if m.get("status") == "ok" else m
    order = sorted((w for w in worlds if w != "household"), key=lambda w: int(w.split("-")[1])) + \
        (["household"] if "household" in worlds else [])
    return {w: worlds[w] for w in order}, reasoners, seed


def merge_over_seeds(files: list[str]) -> tuple[dict[str, Any], list[str], list[int]]:
    """Family results of ``--json`` runs with different split seeds, averaged per world and reasoner:
    each seed's files are merged (:func:`merge`), then MRR, NLL, ECE and training seconds are averaged
    over the seeds, keeping only the worlds and reasoners that every seed scored. Returns (results,
    reasoners, seeds)."""
    by_seed: dict[int, list[str]] = {}
    for f in files:
        by_seed.setdefault(int(json.loads(Path(f).read_text())["seed"]), []).append(f)
    runs = {seed: merge(group) for seed, group in sorted(by_seed.items())}
    seeds = list(runs)
    first = runs[seeds[0]][0]
    reasoners = [r for r in runs[seeds[0]][1] if all(r in rs for _, rs, _ in runs.values())]
    out: dict[str, Any] = {}
    for w in first:
        if not all(w in res for res, _, _ in runs.values()):
            continue
        row: dict[str, Any] = {"_info": first[w].get("_info", {})}
        for n in reasoners + ["bayes"]:
            ms = [res[w].get(n, {}) for res, _, _ in runs.values()]
            if all(m.get("status") == "ok" for m in ms):
                row[n] = {"status": "ok", "seeds": len(ms),
                          **{k: statistics.fmean(m[k] for m in ms) for k in ("mrr", "nll", "ece", "train_s")}}
        out[w] = row
    return out, reasoners, seeds
