"""Reasoners over a family of generated worlds and the built-in household world; prints tables.

Per world and reasoner: missing-one MRR as a ratio to the exact Bayes posterior (``bayes``), NLL,
ECE and training seconds; per reasoner the median and the minimum ratio over the family, the median
NLL (and NLL / bayes), ECE and training time. Optional: known-k MRR per k (median over worlds) and a
learning curve over the number of training objects on a few worlds.

    .venv/bin/python benchmarks/worlds.py --family test --threads 1                # the figures to quote
    .venv/bin/python benchmarks/worlds.py --family dev --reasoners link-ae,cooccur   # choosing defaults
    .venv/bin/python benchmarks/worlds.py --family test --known-k --curve --threads 1
    .venv/bin/python benchmarks/worlds.py --quick                                    # CI-sized smoke run
    .venv/bin/python benchmarks/worlds.py --merge a.json b.json --out family.txt      # chunks -> one table

DEV (seeds 0-9) is for choosing defaults and trying ideas; TEST (seeds 100-119, shapes drawn the same
way) is for quoting figures, and nothing may be chosen on it. Protocol: one object-level 70/15/15
split per world made with ``--seed`` (which also seeds training and sampling), filtered setting,
realistic rank; the household world is evaluated the same way. See docs/worlds.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_REASONERS = "link-ae,link-ar,lca,logreg,tucker-plus,tucker,cooccur"
QUICK_REASONERS = "prior,cooccur,random"
QUICK_SHAPE = dict(objects_per_class=3, instances_per_object=5)


def _seeds(text: str) -> list[int]:
    from linkkb.reasoners.evaluation import parse_seeds

    return parse_seeds(text)


def _median(xs: list[float]) -> float:
    xs = [x for x in xs if not math.isnan(x)]
    return statistics.median(xs) if xs else float("nan")


def _f(x: float, fmt: str = ".3f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def _metrics(res, task: str = "missing-one") -> dict[str, dict[str, Any]]:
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


def run_family(worlds, reasoners: list[str], seed: int, configs: dict, threads: int, known_k: bool,
               household: bool, bar) -> dict[str, dict[str, dict[str, Any]]]:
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
        out[name] = {"_info": info, **_metrics(res)}
    return out


def run_curve(worlds, reasoners: list[str], sizes: list[int], seed: int, configs: dict, threads: int,
              bar) -> dict[str, dict[int, dict[str, dict[str, Any]]]]:
    """world -> N training objects -> reasoner -> metrics, on one fixed test split per world; the
    N training objects are nested subsets (seeded), the validation objects scale with N (15/70)."""
    from linkkb.reasoners.evaluation import evaluate

    names = reasoners + ["bayes"]
    out: dict = {}
    for w in worlds:
        tr, va, te = w.split(seed)
        rng = np.random.default_rng([seed, 0xC0])
        t_obj = rng.permutation(sorted(set(tr.object_ids.tolist())))
        v_obj = rng.permutation(sorted(set(va.object_ids.tolist())))
        out[w.name] = {}
        for n in sizes:
            if n > len(t_obj):
                bar.update(len(names))
                continue
            bar.set_description(f"{w.name} N={n}")
            keep_t = set(t_obj[:n].tolist())
            keep_v = set(v_obj[:max(3, round(n * 15 / 70))].tolist())
            train = tr.subset(np.flatnonzero([o in keep_t for o in tr.object_ids]), "train")
            valid = va.subset(np.flatnonzero([o in keep_v for o in va.object_ids]), "valid")
            res = evaluate(names, seeds=[seed], train=train, valid=valid, test=te, configs=configs,
                           threads=threads, on_run=lambda n_, s: bar.update(1))
            bar.update(sum(1 for r in res.reasoners if not r.ok))
            out[w.name][n] = _metrics(res)
    return out


def curve_worlds(family: str, count: int, quick: bool):
    """The first ``count`` worlds of the family, redrawn with enough objects for 300 training
    objects (about 460 in all, 4 situated instances each; the network is the seed's own)."""
    from linkkb.ontology.worlds import draw_shape, family_seeds, generate_world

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
    if m.get("status") != "ok" or ref.get("status") != "ok" or key not in m:
        return float("nan")
    return m[key] / ref[key] if ref[key] > 0 else float("nan")


def family_tables(results: dict, reasoners: list[str]) -> str:
    from linkkb.ontology.text import table

    worlds = [w for w in results if w != "household"]
    rows = []
    for w in worlds + (["household"] if "household" in results else []):
        r = results[w]
        info = r.get("_info", {})
        cells = []
        for n in reasoners:
            m = r.get(n, {})
            cells.append(_f(ratio(m, r["bayes"])) if m.get("status") == "ok" else m.get("status", "-"))
        rows.append([w, info.get("observations", ""), info.get("objects", ""), info.get("objects_per_class", ""),
                     info.get("roles", ""), _f(r["bayes"].get("mrr", float("nan")))] + cells)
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
        summary.append([n, f"{len(ok)}/{len(worlds)}", _f(_median(rat)), _f(min(rat) if rat else float("nan")),
                        _f(_median(nll)), _f(_median(nll_r)), _f(100 * _median(ece), ".1f"),
                        _f(_median(secs), ".1f"), _f(max(secs) if secs else float("nan"), ".1f"),
                        _f(ratio(hh.get(n, {}), hh.get("bayes", {}))) if hh else "-"])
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
            rows.append([f"{lo}-{hi}", len(band)] + [_f(_median([ratio(results[w].get(n, {}), results[w]["bayes"])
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


def _recipe_of(net: str, reasoners: list[str]) -> str | None:
    """The recipe a network is held to: its own, else the public code's (link-ae-paper), else none."""
    for r in (RECIPES[net], "link-ae-paper"):
        if r in reasoners:
            return r
    return None


def recipe_check(results: dict, reasoners: list[str]) -> str:
    """Each network against its paper recipe (``--recipes``; link-ar against link-ae-paper when its own
    recipe did not run), world by world: on how many worlds its MRR is at least the recipe's, and by
    how much it falls short where it does not."""
    worlds = [w for w in results if w != "household"] + (["household"] if "household" in results else [])
    lines = []
    for net in RECIPES:
        recipe = _recipe_of(net, reasoners)
        if net not in reasoners or recipe is None:
            continue
        both = [w for w in worlds if results[w].get(net, {}).get("status") == "ok"
                and results[w].get(recipe, {}).get("status") == "ok"]
        short = [(w, results[w][net]["mrr"] - results[w][recipe]["mrr"]) for w in both
                 if results[w][net]["mrr"] < results[w][recipe]["mrr"]]
        diffs = [results[w][net]["mrr"] - results[w][recipe]["mrr"] for w in both if w != "household"]
        lines.append(f"  {net} >= {recipe}: {len(both) - len(short)} of {len(both)} worlds; median difference "
                     f"{_f(_median(diffs), '+.3f')} MRR" + (" (short: " + ", ".join(f"{w} {d:+.3f}" for w, d in short)
                                                            + ")" if short else ""))
    return "against the paper recipe (missing-one MRR, household included):\n" + "\n".join(lines) if lines else ""


def known_k_table(results: dict, reasoners: list[str]) -> str:
    from linkkb.ontology.text import table

    worlds = [w for w in results if w != "household"]
    ks = sorted({k for w in worlds for n in reasoners + ["bayes"] for k in results[w].get(n, {}).get("per_k", {})})
    if not ks:
        return ""
    rows = []
    for n in reasoners + ["bayes"]:
        rows.append([n] + [_f(100 * _median([results[w][n]["per_k"].get(k, float("nan")) for w in worlds
                                             if "per_k" in results[w].get(n, {})]), ".1f") for k in ks])
    text = ("known-k: MRR (%) per k, median over worlds (novel relations, filtered, up to 200 samples per k)\n"
            + table(rows, ["reasoner"] + [f"k={k}" for k in ks]))
    if "link-ae" in reasoners and "link-ar" in reasoners:
        ae = {k: _median([results[w]["link-ae"]["per_k"].get(k, float("nan")) for w in worlds
                          if "per_k" in results[w].get("link-ae", {})]) for k in ks}
        ar = {k: _median([results[w]["link-ar"]["per_k"].get(k, float("nan")) for w in worlds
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
        rows.append([f"k={k}", _f(100 * float(np.median(d)), "+.1f"),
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
                cells.append(_f(float(np.mean(vals))) if vals else "-")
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
    from linkkb.ontology.worlds import world_from_schema_name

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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--family", default="dev", choices=["dev", "test"])
    ap.add_argument("--worlds", default=None, metavar="SEEDS", help="world seeds instead of the family's, e.g. 100-104")
    ap.add_argument("--reasoners", default=None, help=f"comma-separated (default {DEFAULT_REASONERS}); bayes is added")
    ap.add_argument("--seed", type=int, default=0, help="split, training and sampling seed (default 0)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    ap.add_argument("--known-k", action="store_true", help="also known-k (k <= 10, 200 samples per k)")
    ap.add_argument("--curve", action="store_true", help="also a learning curve over training objects")
    ap.add_argument("--curve-only", action="store_true", help="only the learning curve")
    ap.add_argument("--curve-sizes", default="20,50,100,300")
    ap.add_argument("--curve-worlds", type=int, default=3, help="how many of the family's worlds (default 3)")
    ap.add_argument("--no-household", action="store_true", help="leave the built-in world out")
    ap.add_argument("--recipes", action="store_true",
                    help=f"also the paper recipes ({', '.join(RECIPES.values())}) and each network against its recipe")
    ap.add_argument("--set", action="append", default=[], metavar="REASONER.KEY=VALUE")
    ap.add_argument("--quick", action="store_true",
                    help=f"smoke run: 2 shrunk worlds, {QUICK_REASONERS}, curve sizes 10,20")
    ap.add_argument("--json", default=None, metavar="FILE", help="write every number as JSON")
    ap.add_argument("--out", default=None, metavar="FILE", help="also write the report to FILE")
    ap.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                    help="print the family tables of earlier --json runs (chunks of worlds) as one; trains nothing")
    args = ap.parse_args(argv)
    if args.merge:
        results, reasoners, seed = merge(args.merge)
        parts = [f"worlds benchmark, merged from {', '.join(Path(f).name for f in args.merge)}: "
                 f"{sum(w != 'household' for w in results)} worlds",
                 family_tables(results, reasoners)]
        parts += [t for t in (data_table(results, reasoners), logreg_check(results, reasoners),
                              recipe_check(results, reasoners), known_k_table(results, reasoners)) if t]
        print("\n\n".join(parts))
        if args.out:
            Path(args.out).write_text("\n\n".join(parts) + "\n")
        if args.json:
            Path(args.json).write_text(json.dumps({"merged": args.merge, "seed": seed, "reasoners": reasoners,
                                                   "worlds": results}, indent=1, default=float))
        return 0

    from tqdm import tqdm

    from linkkb.commands.evaluate import parse_sets
    from linkkb.ontology.worlds import family_seeds, generate_world

    t0 = time.perf_counter()
    reasoners = [r for r in (args.reasoners or (QUICK_REASONERS if args.quick else DEFAULT_REASONERS)).split(",")
                 if r and r != "bayes"]
    if args.recipes:
        reasoners += [r for r in RECIPES.values() if r not in reasoners]
    seeds = _seeds(args.worlds) if args.worlds else list(family_seeds(args.family))
    sizes = [int(s) for s in ("10,20" if args.quick and args.curve_sizes == "20,50,100,300"
                              else args.curve_sizes).split(",")]
    if args.quick:
        seeds = seeds[:2]
    worlds = [generate_world(s, **(QUICK_SHAPE if args.quick else {})) for s in seeds]
    configs = parse_sets(args.set)
    do_family = not args.curve_only
    do_curve = args.curve or args.curve_only
    household = do_family and not args.no_household and not args.quick
    cworlds = curve_worlds(args.family, args.curve_worlds, args.quick) if do_curve else []
    total = (len(worlds) + household) * (len(reasoners) + 1) * do_family + len(cworlds) * len(sizes) * (len(reasoners) + 1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    which = (f"seeds {seeds[0]}..{seeds[-1]}, {len(seeds)} worlds{', shrunk for --quick' if args.quick else ''}"
             if do_family else f"learning curve only: {', '.join(w.name for w in cworlds)} redrawn with more objects")
    header = (f"worlds benchmark: family {args.family} ({which}), split/training seed {args.seed}, torch threads "
              f"{args.threads}, load average at start {load:.1f}, {os.cpu_count()} CPUs\n"
              f"command: {' '.join([Path(sys.argv[0]).name] + (argv if argv is not None else sys.argv[1:]))}")
    print(header, flush=True)
    parts = [header]
    out: dict[str, Any] = {"family": args.family, "seeds": seeds, "seed": args.seed, "threads": args.threads,
                           "reasoners": reasoners, "configs": configs}
    with tqdm(total=total, file=sys.stderr, unit="run", dynamic_ncols=True) as bar:
        if do_family:
            results = run_family(worlds, reasoners, args.seed, configs, args.threads, args.known_k, household, bar)
            out["worlds"] = results
            parts.append(family_tables(results, reasoners))
            for extra in (data_table(results, reasoners), logreg_check(results, reasoners),
                          recipe_check(results, reasoners), known_k_table(results, reasoners) if args.known_k else ""):
                if extra:
                    parts.append(extra)
            print("\n\n".join(parts[1:]), flush=True)
        if do_curve:
            curve = run_curve(cworlds, reasoners, sizes, args.seed, configs, args.threads, bar)
            out["curve"] = {w: {str(n): v for n, v in d.items()} for w, d in curve.items()}
            parts.append(curve_table(curve, reasoners, sizes))
            print(parts[-1], flush=True)
    problems = sorted({f"{n}: {m['status']}: {m.get('error')}" for w in out.get("worlds", {}).values()
                       for n, m in w.items() if n != "_info" and m.get("status") != "ok"})
    if problems:
        parts.append("not scored:\n" + "\n".join(f"  {p}" for p in problems))
        print(parts[-1])
    parts.append(f"wall time {time.perf_counter() - t0:.0f} s")
    print(parts[-1])
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=float))
    if args.out:
        Path(args.out).write_text("\n\n".join(parts) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
