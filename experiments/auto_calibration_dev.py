"""DEV only: does a post-hoc calibration of ``auto``'s answer (fitted on the validation objects, no
retraining) lower the test NLL / bayes on both constructions of worlds?

Per DEV world (split seed 0): ``auto`` is trained once with its defaults; its chosen answer and the
per-role blend answer the validation objects' missing-one queries (the blend cross-fitted by object,
as ``auto`` scores it) and the test split's. Calibrations fitted on the validation answers, each
scored on test (NLL as a ratio to the exact posterior; a monotone map per row leaves the ranks and
so the MRR as they are):

- ``none``: as ``auto`` answers today;
- ``T-global``: one temperature, ``p ** (1 / T)`` renormalised over the row's values;
- ``T-kind``: one temperature per role kind (situational single-valued, immutable single-valued,
  multi-valued);
- ``T-role``: one per target role, its log shrunk toward the global one by
  ``objects / (objects + 10)`` (the networks' own rule);
- ``floor-kind``: ``(1 - e) p + e u`` with ``u`` uniform over the role's values, one ``e`` per kind;
- ``T+floor-kind``: the kind temperature, then the kind floor;
- ``T-kind-if-blend``: ``T-kind`` where ``auto`` chose the blend (whose validation answers are
  cross-fitted), ``none`` where it chose a network (which stopped early on those same objects, so
  its validation answers look sharper than its test answers).

    .venv/bin/python experiments/auto_calibration_dev.py fit --generator family --worlds 0-4
    .venv/bin/python experiments/auto_calibration_dev.py fit --generator products --worlds 0-4
    .venv/bin/python experiments/auto_calibration_dev.py table --json experiments/auto-calibration-dev.json

``fit`` keeps each world's answers in ``--cache`` (one ``.npz`` per world), so ``table`` refits the
calibrations without training again.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

KINDS = ("situational", "immutable", "multi-valued")
VARIANTS = ("none", "T-global", "T-kind", "T-role", "floor-kind", "T+floor-kind", "T-kind-if-blend")
LOG_T = np.linspace(np.log(0.25), np.log(4.0), 81)
FLOORS = np.concatenate([[0.0], np.logspace(-4, np.log10(0.5), 60)])


def role_kinds(schema) -> np.ndarray:
    """Each role's kind index into ``KINDS``."""
    return np.array([2 if r.multi_valued else (0 if r.mutable else 1) for r in schema.roles])


def fit_world(generator: str, seed: int, cache: Path, quick: bool = False) -> None:
    """Train ``auto`` on one DEV world and keep its validation and test answers."""
    import torch

    sys.path.insert(0, "benchmarks")
    from worlds import make_world

    from linkkb.reasoners import blend
    from linkkb.reasoners.auto import Auto
    from linkkb.reasoners.bayes import Bayes
    from linkkb.reasoners.metrics import candidate_mask, missing_one

    torch.set_num_threads(1)
    world = make_world(generator, seed, quick)
    tr, va, te = world.split(0)
    t0 = time.perf_counter()
    auto = Auto(world.schema, threads=1).fit(tr, va, seed=0)
    vb, vt, vrow = missing_one(va)
    tb, tt, _ = missing_one(te)
    objects = np.asarray(va.object_ids)[vrow]
    out = {"vt": vt, "tt": tt, "vrole": vb.target, "trole": tb.target,
           "vcand": candidate_mask(world.schema, vb), "tcand": candidate_mask(world.schema, tb),
           "vobj": objects, "kinds": role_kinds(world.schema),
           "bayes": Bayes(world.schema).predict(tb)[np.arange(len(tt)), tt]}
    for name in ("blend", auto.fit_info["choice"]):
        members, w = auto.rows[name]
        pv = [m.predict(vb) for m in members]
        out[f"{name}_v"] = (blend.crossfit(pv, vt, vb.target, objects, world.schema.n_roles, 0)
                            if name == "blend" else blend.apply(pv, vb.target, w))
        out[f"{name}_t"] = blend.apply([m.predict(tb) for m in members], tb.target, w)
    out["auto_v"], out["auto_t"] = out[f"{auto.fit_info['choice']}_v"], out[f"{auto.fit_info['choice']}_t"]
    cache.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(cache / f"{world.name}.npz", choice=auto.fit_info["choice"],
                        seconds=time.perf_counter() - t0, **{k: v for k, v in out.items() if k not in ("vobj",)},
                        vobj=np.array([str(o) for o in objects]))
    print(f"{world.name}: choice {auto.fit_info['choice']}, {time.perf_counter() - t0:.0f} s", flush=True)


def tempered(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Rows of ``p`` raised to ``1 / t`` (per row) and renormalised; zeros stay zero."""
    with np.errstate(divide="ignore"):
        lp = np.where(p > 0, np.log(np.maximum(p, 1e-300)), -np.inf) / t[:, None]
    lp -= lp.max(1, keepdims=True)
    q = np.exp(lp)
    return q / q.sum(1, keepdims=True)


def floored(p: np.ndarray, cand: np.ndarray, e: np.ndarray) -> np.ndarray:
    u = cand / np.maximum(cand.sum(1, keepdims=True), 1)
    return (1 - e[:, None]) * p + e[:, None] * u


def nll(p: np.ndarray, true: np.ndarray) -> float:
    return float(-np.log(np.maximum(p[np.arange(len(true)), true], 1e-12)).mean())


def best(grid: np.ndarray, loss) -> float:
    return float(grid[int(np.argmin([loss(g) for g in grid]))])


def fit_t(p: np.ndarray, true: np.ndarray) -> float:
    return float(np.exp(best(LOG_T, lambda lt: nll(tempered(p, np.full(len(p), np.exp(lt))), true))))


def fit_e(p: np.ndarray, cand: np.ndarray, true: np.ndarray) -> float:
    return best(FLOORS, lambda e: nll(floored(p, cand, np.full(len(p), e)), true))


def per_group(groups_v: np.ndarray, groups_t: np.ndarray, fit, n: int, default: float) -> tuple[np.ndarray, np.ndarray]:
    """A parameter fitted per group on validation (``default`` for a group with under 30 queries),
    as per-query arrays for validation and test."""
    par = np.full(n, default)
    for g in range(n):
        sel = groups_v == g
        if sel.sum() >= 30:
            par[g] = fit(sel)
    return par[groups_v], par[groups_t]


def calibrate(d: dict, row: str) -> dict[str, float]:
    """Test NLL / bayes of every variant for one world's ``row`` (``auto`` or ``blend``)."""
    pv, pt, vt, tt = d[f"{row}_v"], d[f"{row}_t"], d["vt"], d["tt"]
    kv, kt = d["kinds"][d["vrole"]], d["kinds"][d["trole"]]
    nb = float(-np.log(np.maximum(d["bayes"], 1e-12)).mean())
    out = {"none": nll(pt, tt) / nb}
    g = fit_t(pv, vt)
    out["T-global"] = nll(tempered(pt, np.full(len(pt), g)), tt) / nb
    tkv, tkt = per_group(kv, kt, lambda s: fit_t(pv[s], vt[s]), len(KINDS), g)
    out["T-kind"] = nll(tempered(pt, tkt), tt) / nb
    n_obj = len(set(d["vobj"].tolist()))
    lam = n_obj / (n_obj + 10.0)
    n_roles = len(d["kinds"])
    _, trt = per_group(d["vrole"], d["trole"], lambda s: np.exp(lam * np.log(fit_t(pv[s], vt[s])) + (1 - lam) * np.log(g)),
                       n_roles, g)
    out["T-role"] = nll(tempered(pt, trt), tt) / nb
    _, ekt = per_group(kv, kt, lambda s: fit_e(pv[s], d["vcand"][s], vt[s]), len(KINDS), 0.0)
    out["floor-kind"] = nll(floored(pt, d["tcand"], ekt), tt) / nb
    qv, qt = tempered(pv, tkv), tempered(pt, tkt)
    _, e2t = per_group(kv, kt, lambda s: fit_e(qv[s], d["vcand"][s], vt[s]), len(KINDS), 0.0)
    out["T+floor-kind"] = nll(floored(qt, d["tcand"], e2t), tt) / nb
    out["T-kind-if-blend"] = out["T-kind"] if row == "blend" or str(d["choice"]) == "blend" else out["none"]
    out["T_global"] = g
    return out


def table(cache: Path, json_out: Path | None) -> None:
    results: dict[str, dict] = {}
    for f in sorted(cache.glob("*.npz"), key=lambda f: (f.stem.split("-")[0], int(f.stem.split("-")[1]))):
        d = dict(np.load(f, allow_pickle=False))
        results[f.stem] = {"choice": str(d["choice"]), "seconds": float(d["seconds"]),
                           **{row: calibrate(d, row) for row in ("auto", "blend")}}
    lines = []
    for gen in ("world", "products"):
        worlds = [w for w in results if w.startswith(gen + "-")]
        if not worlds:
            continue
        lines.append(f"{'family' if gen == 'world' else 'products'}: DEV {', '.join(worlds)}; split seed 0; "
                     "missing-one, test NLL / bayes: median over worlds (+worlds better / -worse than none)")
        for row in ("auto", "blend"):
            base = [results[w][row]["none"] for w in worlds]
            cells = []
            for v in VARIANTS:
                vals = [results[w][row][v] for w in worlds]
                better = sum(x < b - 1e-9 for x, b in zip(vals, base))
                worse = sum(x > b + 1e-9 for x, b in zip(vals, base))
                cells.append(f"{v} {statistics.median(vals):.3f} (+{better}/-{worse})")
            lines.append(f"  {row:5s}: " + "  ".join(cells))
    text = "\n".join(lines)
    print(text)
    if json_out:
        json_out.write_text(json.dumps({"worlds": results, "table": text}, indent=1))
        json_out.with_suffix(".txt").write_text(text + "\n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=["fit", "table"])
    ap.add_argument("--generator", default="family", choices=["family", "products"])
    ap.add_argument("--worlds", default="0-9")
    ap.add_argument("--cache", default="/tmp/linkkb-auto-calibration-dev")
    ap.add_argument("--json", default=None)
    ap.add_argument("--quick", action="store_true", help="shrunk worlds: a smoke test, not a result")
    args = ap.parse_args()
    if args.mode == "table":
        table(Path(args.cache), Path(args.json) if args.json else None)
        return 0
    from linkkb.reasoners.evaluation import parse_seeds

    for s in parse_seeds(args.worlds):
        if s >= 100:
            raise SystemExit("DEV worlds only (seeds 0-9)")
        fit_world(args.generator, s, Path(args.cache), args.quick)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
