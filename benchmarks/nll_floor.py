"""How low can a learner's NLL go on a world's test split, given the training objects? Prints a table.

The exact posterior (``bayes``) knows the world's tables; a reasoner must learn them from the 70% of
each class's objects that train (2-20 per class), so part of its NLL above bayes is the price of
estimating tables from a handful of objects, which no reasoner can avoid. This script measures that
price with a learner told far more than any reasoner gets:

- the network's **structure** (which roles share a hub, the interaction groups, the three-way flags),
  the label-noise rates and the class prior;
- every **hidden value** of the training data: each training object's class and subtype, each
  situated instance's state, and the true (noise-free) value of every role, missing ones included.

It estimates each table by counting those true values over the training objects and instances, shrunk
toward the class-level (pooled) counts as the generator builds them (a class effect plus a subtype or
state effect), then answers with the exact posterior of that estimated network. Two smoothings: one
chosen on the validation split's missing-one NLL (what a learner could do), and the best on the test
queries themselves (optimistic: a floor no honest choice can beat). The columns are NLL / bayes and
MRR / bayes on the same missing-one test queries (filtered, realistic rank) that
``benchmarks/worlds.py`` scores, with the same split seed.

    .venv/bin/python benchmarks/nll_floor.py --family test --json docs/results/nll-floor.json --out docs/results/nll-floor.txt
    .venv/bin/python benchmarks/nll_floor.py --family test --worlds 100 --curve-worlds 2 \
        --compare-curve docs/results/worlds-test-curve.json        # and the learning curve's splits
    .venv/bin/python benchmarks/nll_floor.py --family dev --worlds 0-3
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from linkkb.ontology.generators.family import World, family_seeds, generate_world

ALPHAS = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0)         # pseudo-counts toward the pooled (class-level or global) table
BETAS = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)     # pseudo-counts of a (class, subtype | state) cell toward its class


class RecordingWorld(World):
    """A world that, while it draws its observations, keeps every hidden value it draws: per object
    (in object-id order) its true object values with ``"_z"``, and per instance ``(state, values)``."""

    def __post_init__(self) -> None:
        self.records: list[tuple[dict, list[tuple[int, dict]]]] = []
        super().__post_init__()

    def _draw_object(self, rng: np.random.Generator, c: int) -> dict:
        out = super()._draw_object(rng, c)
        self.records.append((out, []))
        return out

    def _draw_situation(self, rng: np.random.Generator, c: int, z: int) -> dict:
        out = super()._draw_situation(rng, c, z)
        self.records[-1][1].append((out["_s"], out))
        return out


def recorded_world(world: World) -> RecordingWorld:
    """``world`` redrawn (same seed and shape, so the same observations) with its hidden values recorded."""
    rec = RecordingWorld(world.seed, world.shape, dict(world.overrides))
    if rec.observations != world.observations:
        raise RuntimeError(f"{world.name}: the recording world drew other observations than the world")
    return rec


def _shrink(n: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """``n[a, b, v]`` counts -> ``p[a, b, v]``: each (a, b) cell shrunk by ``beta`` pseudo-counts toward
    its ``a``'s pooled table, itself shrunk by ``alpha`` toward the global table (add-one smoothed)."""
    k = n.shape[-1]
    glob = (n.sum((0, 1)) + 1.0) / (n.sum() + k)
    pooled = (n.sum(1) + alpha * glob) / (n.sum((1, 2))[:, None] + alpha)
    return (n + beta * pooled[:, None, :]) / (n.sum(2, keepdims=True) + beta)


def _presence(hits: np.ndarray, n: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """Presence rates ``[a, b, v]`` from hit counts and cell sizes ``n[a, b]``, shrunk the same way."""
    glob = (hits.sum((0, 1)) + 0.5) / (n.sum() + 1.0)
    pooled = (hits.sum(1) + alpha * glob) / (n.sum(1)[:, None] + alpha)
    return (hits + beta * pooled[:, None, :]) / (n[:, :, None] + beta)


def count_tables(world: RecordingWorld, train_objects: set[int]) -> dict[str, Any]:
    """The counts every table is estimated from, over the training objects' hidden values (they do not
    depend on the smoothing, so a smoothing grid counts once): subtypes per class, states per
    (class, subtype), and per role its values per hub cell (an interaction child: per hub class or
    state and parents' values; a multi-valued role: hits and cell sizes)."""
    s = world.shape
    nc, nz, ns = s.n_classes, s.n_subtypes, s.n_states
    units: dict[str, list] = {"object": [], "situation": []}     # (hub a, hub b, h, values)
    n_cz, n_czs = np.zeros((nc, nz)), np.zeros((nc, nz, ns))
    for oid in sorted(train_objects):
        obj, insts = world.records[oid]
        c, z = obj[0], obj["_z"]
        n_cz[c, z] += 1
        units["object"].append((c, z, c, obj))
        for st, vals in insts:
            n_czs[c, z, st] += 1
            units["situation"].append((c, st, st, vals))
    roles: dict[int, Any] = {}
    for g in world.groups:
        if g.kind == "class":
            continue
        hub_b, rows = (nz if g.level == "object" else ns), units[g.level]
        if g.kind == "multi":
            (r,) = g.roles
            hits, n = np.zeros((nc, hub_b, world.roles[r].n_values)), np.zeros((nc, hub_b))
            for a, b, _, vals in rows:
                hits[a, b, vals[r]] += 1
                n[a, b] += 1
            roles[r] = (hits, n)
            continue
        *parents, child = g.roles if g.kind in ("sparse", "xor") else (*g.roles, None)
        for p in parents:
            cnt = np.zeros((nc, hub_b, world.roles[p].n_values))
            for a, b, _, vals in rows:
                cnt[a, b, vals[p]] += 1
            roles[p] = cnt
        if child is not None:
            roles[child] = _child_counts(world, parents, child, rows)
    return {"n_cz": n_cz, "n_czs": n_czs, "roles": roles}


def _child_counts(world: World, parents: list[int], child: int, rows: list) -> np.ndarray:
    """``[h, x1 * x2, v]``: an interaction child's values per hub class or state and parents' values."""
    k2 = world.roles[parents[1]].n_values if len(parents) > 1 else 1
    cnt = np.zeros((world.table[child].shape[0], world.roles[parents[0]].n_values * k2, world.roles[child].n_values))
    for _, _, h, vals in rows:
        x2 = vals[parents[1]] if len(parents) > 1 else 0
        cnt[h, vals[parents[0]] * k2 + x2, vals[child]] += 1
    return cnt


def estimate(world: World, counts: dict[str, Any], alpha: float, beta: float) -> World:
    """A copy of ``world`` whose tables are the smoothed ``counts`` (:func:`count_tables`)."""
    est = copy.copy(world)
    est.p_z = _shrink(counts["n_cz"][:, None, :], alpha, beta)[:, 0, :]
    est.p_s = _shrink(counts["n_czs"], alpha, beta)
    est.table = {}
    for g in world.groups:
        if g.kind == "class":
            continue
        for r in g.roles:
            c = counts["roles"][r]
            if g.kind == "multi":
                est.table[r] = _presence(*c, alpha, beta)
            elif g.kind in ("sparse", "xor") and r == g.roles[-1]:
                est.table[r] = _child_table(world, g, c, alpha, beta)
            else:
                est.table[r] = _shrink(c, alpha, beta)
    return est


def fit_tables(world: RecordingWorld, train_objects: set[int], alpha: float, beta: float) -> World:
    """A copy of ``world`` whose tables are estimated from the training objects' hidden values."""
    return estimate(world, count_tables(world, train_objects), alpha, beta)


def _child_table(world: World, g: Any, cnt: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """``[h, x1, x2, v]`` from the child's counts; pooled over ``h`` unless the group is three-way (the
    structure the learner is told), else each (h, parents) cell shrunk toward the parents' pooled table."""
    *parents, child = g.roles
    k1 = world.roles[parents[0]].n_values
    k2 = world.roles[parents[1]].n_values if len(parents) > 1 else 1
    kc = world.roles[child].n_values
    glob = (cnt.sum((0, 1)) + 1.0) / (cnt.sum() + kc)
    cx = cnt.sum(0)
    pooled = (cx + alpha * glob) / (cx.sum(1, keepdims=True) + alpha)            # [x, v]
    if g.three_way:
        p = (cnt + beta * pooled[None]) / (cnt.sum(2, keepdims=True) + beta)
    else:
        p = np.broadcast_to(pooled[None], cnt.shape)
    return np.ascontiguousarray(p).reshape(cnt.shape[0], k1, k2, kc)


class EstimatedPosterior:
    """The exact posterior of an estimated network, with the ``predict`` of a reasoner."""

    def __init__(self, world: World, schema: Any) -> None:
        from linkkb.reasoners.bayes_worlds import WorldPosterior

        self.schema = schema
        self.posterior = WorldPosterior(world, schema)

    def predict(self, batch: Any) -> np.ndarray:
        from linkkb.reasoners.base import normalise_rows

        return normalise_rows(self.posterior.predict(batch), batch, self.schema)


def score(model: Any, q: Any, schema: Any) -> dict[str, float]:
    """Missing-one MRR and NLL of ``model`` on the ranking queries ``q`` (the harness's own scoring)."""
    from linkkb.reasoners.evaluation.scoring import predict_checked, score_ranking

    overall = score_ranking("missing-one", q, predict_checked(model, q.batch), schema, 0.0).overall
    return {"mrr": float(overall["mrr"]), "nll": float(overall["nll"])}


def floor_of_splits(world: RecordingWorld, train: Any, valid: Any, test: Any) -> dict[str, Any]:
    """bayes and the told-everything learner (both smoothings) on one split of a recorded world."""
    from linkkb.reasoners.evaluation.queries import make_splits, missing_one_queries
    from linkkb.reasoners.registry import create

    schema = train.schema
    q_test = missing_one_queries(make_splits(train, test, valid))
    q_valid = missing_one_queries(make_splits(train, valid))
    bayes = score(create("bayes", schema, world=world.spec), q_test, schema)
    objects = {int(o) for o in set(train.object_ids.tolist())}
    counts = count_tables(world, objects)
    grid = []
    for alpha in ALPHAS:
        for beta in BETAS:
            model = EstimatedPosterior(estimate(world, counts, alpha, beta), schema)
            grid.append({"alpha": alpha, "beta": beta, "valid_nll": score(model, q_valid, schema)["nll"],
                         **score(model, q_test, schema)})
    on_valid = min(grid, key=lambda g: g["valid_nll"])
    on_test = min(grid, key=lambda g: g["nll"])
    return {"world": world.name, "objects": world.shape.n_objects, "train_objects": len(objects),
            "objects_per_class": world.shape.objects_per_class, "queries": len(q_test), "bayes": bayes,
            "chosen_on_valid": on_valid, "best_on_test": on_test}


def floor_of_world(seed: int, split_seed: int) -> dict[str, Any]:
    """The floor on world ``seed``'s object-level split (as ``benchmarks/worlds.py`` makes it)."""
    world = recorded_world(generate_world(seed))
    return floor_of_splits(world, *world.split(split_seed))


def floor_curve(family: str, count: int, sizes: list[int], split_seed: int) -> dict[str, dict[int, dict]]:
    """world -> N -> the floor on the learning curve's splits (``benchmarks/worlds.py --curve``)."""
    from linkkb.reasoners.evaluation.families import curve_splits, curve_worlds

    out: dict[str, dict[int, dict]] = {}
    for w in curve_worlds(family, count, quick=False):
        rec = recorded_world(w)
        out[w.name] = {n: floor_of_splits(rec, *sp) for n, sp in curve_splits(rec, sizes, split_seed).items()
                       if sp is not None}
    return out


def curve_report(curve: dict[str, dict[int, dict]], sizes: list[int], compare: str | None) -> str:
    """Mean NLL / bayes over the curve's worlds per N, beside the reasoners of a ``--curve`` JSON."""
    from linkkb.ontology.text import table

    def mean(xs: list[float]) -> str:
        return f"{np.mean(xs):.3f}" if xs else "-"

    rows = []
    for key, label in (("chosen_on_valid", "told-everything, valid-chosen"), ("best_on_test", "told-everything, test-best")):
        rows.append([label] + [mean([c[n][key]["nll"] / c[n]["bayes"]["nll"] for c in curve.values() if n in c])
                               for n in sizes])
    if compare:
        other = {w: d for w, d in json.loads(Path(compare).read_text()).get("curve", {}).items() if w in curve}
        names = sorted({r for w in other.values() for d in w.values() for r in d if r not in ("_info", "bayes")})
        for r in names:
            rows.append([r] + [mean([d[str(n)][r]["nll"] / d[str(n)]["bayes"]["nll"] for d in other.values()
                                     if str(n) in d and r in d[str(n)]]) for n in sizes])
    return ("learning curve: missing-one NLL / bayes by number of training objects (mean over "
            f"{', '.join(curve)}; fixed test split)\n" + table(rows, ["learner"] + [f"N={n}" for n in sizes]))


def compare_nll(path: str | None) -> dict[str, dict[str, float]]:
    """world -> reasoner -> NLL / bayes, from a ``benchmarks/worlds.py --json`` file of the same split."""
    if not path:
        return {}
    data = json.loads(Path(path).read_text())["worlds"]
    out: dict[str, dict[str, float]] = {}
    for w, d in data.items():
        if "bayes" in d and d["bayes"].get("nll"):
            out[w] = {r: m["nll"] / d["bayes"]["nll"] for r, m in d.items()
                      if r not in ("_info", "bayes") and m.get("nll") is not None}
    return out


def report(rows: list[dict[str, Any]], others: dict[str, dict[str, float]], reasoners: list[str]) -> str:
    """The per-world table and the family medians."""
    from linkkb.ontology.text import table

    def ratio(r: dict, key: str) -> float:
        return r[key]["nll"] / r["bayes"]["nll"]

    head = ["world", "objects", "train obj", "obj/cls", "queries", "bayes NLL", "NLL/b valid-chosen",
            "NLL/b test-best", "MRR/b valid-chosen"] + [f"{r} NLL/b" for r in reasoners]
    body = []
    for r in rows:
        extra = [others.get(r["world"], {}).get(n) for n in reasoners]
        body.append([r["world"], r["objects"], r["train_objects"], r["objects_per_class"], r["queries"],
                     f"{r['bayes']['nll']:.3f}", f"{ratio(r, 'chosen_on_valid'):.3f}",
                     f"{ratio(r, 'best_on_test'):.3f}",
                     f"{r['chosen_on_valid']['mrr'] / r['bayes']['mrr']:.3f}"]
                    + [f"{x:.3f}" if x is not None else "-" for x in extra])
    med = ["median", "", "", "", "", f"{np.median([r['bayes']['nll'] for r in rows]):.3f}",
           f"{np.median([ratio(r, 'chosen_on_valid') for r in rows]):.3f}",
           f"{np.median([ratio(r, 'best_on_test') for r in rows]):.3f}",
           f"{np.median([r['chosen_on_valid']['mrr'] / r['bayes']['mrr'] for r in rows]):.3f}"]
    for n in reasoners:
        xs = [others[r["world"]][n] for r in rows if n in others.get(r["world"], {})]
        med.append(f"{np.median(xs):.3f}" if xs else "-")
    return table(body + [med], head)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--family", default="test", choices=["dev", "test"])
    ap.add_argument("--worlds", default="", help="a subset of seeds, e.g. 100-104 (say so when quoting)")
    ap.add_argument("--seed", type=int, default=0, help="the object-level split seed (as benchmarks/worlds.py)")
    ap.add_argument("--compare", default=None, help="a worlds.py --json file of the same family and split seed")
    ap.add_argument("--compare-reasoners", default="link-ae,link-ar,logreg")
    ap.add_argument("--curve-worlds", type=int, default=0, help="also the learning curve on this many worlds")
    ap.add_argument("--curve-sizes", default="20,50,100,300")
    ap.add_argument("--compare-curve", default=None, help="a worlds.py --curve JSON (its reasoners beside)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)

    from tqdm import tqdm

    from linkkb.reasoners.evaluation import parse_seeds

    t0 = time.perf_counter()
    seeds = parse_seeds(args.worlds) if args.worlds else list(family_seeds(args.family))
    rows = [floor_of_world(s, args.seed) for s in tqdm(seeds, file=sys.stderr, unit="world")]
    reasoners = [r for r in args.compare_reasoners.split(",") if r] if args.compare else []
    text = (f"# {' '.join(['benchmarks/nll_floor.py'] + (argv if argv is not None else sys.argv[1:]))}\n"
            f"NLL of a learner told the network's structure and every hidden value of the training data, its tables "
            f"counted from the training objects (split seed {args.seed}); ratios to bayes on the same missing-one "
            f"test queries (filtered, realistic rank)\n\n"
            + report(rows, compare_nll(args.compare), reasoners))
    out: dict[str, Any] = {"seed": args.seed, "family": args.family, "worlds": rows}
    if args.curve_worlds:
        sizes = [int(n) for n in args.curve_sizes.split(",")]
        curve = floor_curve(args.family, args.curve_worlds, sizes, args.seed)
        out["curve"] = {w: {str(n): v for n, v in d.items()} for w, d in curve.items()}
        text += "\n\n" + curve_report(curve, sizes, args.compare_curve)
    text += f"\n\nwall time {time.perf_counter() - t0:.0f} s"
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
