"""Reasoners over a family of generated worlds and the built-in household world; prints tables.

Per world and reasoner: missing-one MRR as a ratio to the exact Bayes posterior (``bayes``), NLL,
ECE and training seconds; per reasoner the median and the minimum ratio over the family, the median
NLL (and NLL / bayes), ECE and training time. Optional: known-k MRR per k (median over worlds) and a
learning curve over the number of training objects on a few worlds.

    .venv/bin/python benchmarks/worlds.py --family test --threads 1                # the figures to quote
    .venv/bin/python benchmarks/worlds.py --family dev --reasoners link-ae,cooccur   # choosing defaults
    .venv/bin/python benchmarks/worlds.py --family test --known-k --curve --threads 1
    .venv/bin/python benchmarks/worlds.py --generator products --family dev          # the product worlds
    .venv/bin/python benchmarks/worlds.py --quick                                    # CI-sized smoke run
    .venv/bin/python benchmarks/worlds.py --merge a.json b.json --out family.txt      # chunks -> one table
    .venv/bin/python benchmarks/worlds.py --merge s0.json s1.json s2.json              # other seeds: their mean

DEV (seeds 0-9) is for choosing defaults and trying ideas; TEST (seeds 100-119, shapes drawn the same
way) is for quoting figures, and nothing may be chosen on it. Protocol: one object-level 70/15/15
split per world made with ``--seed`` (which also seeds training and sampling), filtered setting,
realistic rank; the household world is evaluated the same way. See docs/worlds.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from linkkb.reasoners.evaluation.families import (RECIPES, curve_table, curve_worlds, data_table, family_tables,
                                                  known_k_table, logreg_check, merge, merge_over_seeds, recipe_check,
                                                  run_curve, run_family)

DEFAULT_REASONERS = "link-ae,link-ar,lca,logreg,tucker-plus,tucker,cooccur"
QUICK_REASONERS = "prior,cooccur,random"
QUICK_SHAPE = dict(objects_per_class=3, instances_per_object=5)
QUICK_PRODUCTS = dict(n_products=20, instances_per_product=5)


def _seeds(text: str) -> list[int]:
    from linkkb.reasoners.evaluation import parse_seeds

    return parse_seeds(text)


def generator_seeds(generator: str, family: str) -> tuple[int, ...]:
    """The DEV or TEST seeds of a construction of worlds."""
    if generator == "products":
        from linkkb.ontology.generators.products import product_seeds

        return product_seeds(family)
    from linkkb.ontology.generators.family import family_seeds

    return family_seeds(family)


def make_world(generator: str, seed: int, quick: bool) -> Any:
    """The world of ``seed`` of a construction (shrunk for ``--quick``)."""
    if generator == "products":
        from linkkb.ontology.generators.products import generate_products

        return generate_products(seed, **(QUICK_PRODUCTS if quick else {}))
    from linkkb.ontology.generators.family import generate_world

    return generate_world(seed, **(QUICK_SHAPE if quick else {}))


def print_merged(args: argparse.Namespace) -> int:
    """``--merge``: the family tables of earlier ``--json`` runs as one (runs of several split seeds
    averaged per world and reasoner); trains nothing."""
    seeds = sorted({json.loads(Path(f).read_text())["seed"] for f in args.merge})
    if len(seeds) > 1:
        results, reasoners, seeds = merge_over_seeds(args.merge)
        seed: Any = seeds
    else:
        results, reasoners, seed = merge(args.merge)
    parts = [f"worlds benchmark, merged from {', '.join(Path(f).name for f in args.merge)}: "
             f"{sum(w != 'household' for w in results)} worlds"
             + (f"; every metric the mean over split and training seeds {', '.join(map(str, seeds))}"
                if len(seeds) > 1 else ""),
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


def parser() -> argparse.ArgumentParser:
    """The command line."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--family", default="dev", choices=["dev", "test"])
    ap.add_argument("--generator", default="family", choices=["family", "products"],
                    help="which construction of worlds: family (latent hubs; world-N) or products (a tree of "
                         "role dependencies given the class; products-N)")
    ap.add_argument("--worlds", default=None, metavar="SEEDS", help="world seeds instead of the family's, e.g. 100-104")
    ap.add_argument("--reasoners", default=None, help=f"comma-separated (default {DEFAULT_REASONERS}); bayes is added")
    ap.add_argument("--seed", type=int, default=0, help="split, training and sampling seed (default 0)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    ap.add_argument("--known-k", action="store_true", help="also known-k (k <= 10, 200 samples per k)")
    ap.add_argument("--recipes", action="store_true",
                    help=f"also the paper recipes ({', '.join(RECIPES.values())}) and each network against its recipe")
    ap.add_argument("--curve", action="store_true", help="also a learning curve over training objects")
    ap.add_argument("--curve-only", action="store_true", help="only the learning curve")
    ap.add_argument("--curve-sizes", default="20,50,100,300")
    ap.add_argument("--curve-worlds", type=int, default=3, help="how many of the family's worlds (default 3)")
    ap.add_argument("--no-household", action="store_true", help="leave the built-in world out")
    ap.add_argument("--set", action="append", default=[], metavar="REASONER.KEY=VALUE")
    ap.add_argument("--quick", action="store_true",
                    help=f"smoke run: 2 shrunk worlds, {QUICK_REASONERS}, curve sizes 10,20")
    ap.add_argument("--json", default=None, metavar="FILE", help="write every number as JSON")
    ap.add_argument("--out", default=None, metavar="FILE", help="also write the report to FILE")
    ap.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                    help="print the family tables of earlier --json runs (chunks of worlds; several split seeds: their mean) as one; trains nothing")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.merge:
        return print_merged(args)

    from tqdm import tqdm

    from linkkb.app.commands.evaluate import parse_sets
    t0 = time.perf_counter()
    reasoners = [r for r in (args.reasoners or (QUICK_REASONERS if args.quick else DEFAULT_REASONERS)).split(",")
                 if r and r != "bayes"]
    if args.generator == "products" and (args.curve or args.curve_only):
        print("error: --curve is for --generator family only", file=sys.stderr)
        return 2
    seeds = _seeds(args.worlds) if args.worlds else list(generator_seeds(args.generator, args.family))
    sizes = [int(s) for s in ("10,20" if args.quick and args.curve_sizes == "20,50,100,300"
                              else args.curve_sizes).split(",")]
    if args.recipes:
        reasoners += [r for r in RECIPES.values() if r not in reasoners]
    if args.quick:
        seeds = seeds[:2]
    worlds = [make_world(args.generator, s, args.quick) for s in seeds]
    configs = parse_sets(args.set)
    do_family = not args.curve_only
    do_curve = args.curve or args.curve_only
    household = do_family and not args.no_household and not args.quick
    cworlds = curve_worlds(args.family, args.curve_worlds, args.quick) if do_curve else []
    total = (len(worlds) + household) * (len(reasoners) + 1) * do_family + len(cworlds) * len(sizes) * (len(reasoners) + 1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    which = (f"seeds {seeds[0]}..{seeds[-1]}, {len(seeds)} worlds{', shrunk for --quick' if args.quick else ''}"
             if do_family else f"learning curve only: {', '.join(w.name for w in cworlds)} redrawn with more objects")
    header = (f"worlds benchmark: {'product worlds, ' if args.generator == 'products' else ''}family {args.family} ({which}), split/training seed {args.seed}, torch threads "
              f"{args.threads}, load average at start {load:.1f}, {os.cpu_count()} CPUs\n"
              f"command: {' '.join([Path(sys.argv[0]).name] + (argv if argv is not None else sys.argv[1:]))}")
    print(header, flush=True)
    parts = [header]
    out: dict[str, Any] = {"family": args.family, "generator": args.generator, "seeds": seeds, "seed": args.seed, "threads": args.threads,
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
