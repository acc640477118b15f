"""Shared by the DEV scripts that work on mix_cache_dev.py's cache (mix_rules_dev.py,
class_anchored_lca_dev.py, object_lca_dev.py): the cache, the experts' default mixing rule, and the
comparison of a candidate expert with lca inside that rule."""
import os
import statistics as st
import time

import numpy as np

from linkkb.ontology.generators.family import generate_world
from linkkb.reasoners.experts import EXPERT_MARGIN, weight_grid
from linkkb.reasoners.metrics import missing_one, nll as mean_nll, realistic_rank, true_probability
from linkkb.io.sources import load_dataset

CACHE = os.environ.get("MIX_CACHE", "/tmp/linkkb-mix-cache")


def split(world: str):
    """(train, valid, test) of a DEV world seed or "household", split seed 0."""
    return load_dataset().split(0) if world == "household" else generate_world(int(world)).split(seed=0)


def nll(p: np.ndarray, true: np.ndarray) -> float:
    return mean_nll(true_probability(p, true))


def grid(mx: float) -> list[tuple[float, float]]:
    """Weight pairs on a 0.1 grid that sum to at most ``mx``, the all-zero pair first."""
    return [(a / 10, b / 10) for a in range(11) for b in range(11) if a + b <= mx * 10 + 1e-9]


def arith(m, l, g, w):
    return (1 - w[0] - w[1]) * m + w[0] * l + w[1] * g


def default_weights(mv, lv, gv, tv) -> tuple[float, float]:
    """The experts' rule (reasoners/experts.py): the lowest validation NLL on the weight grid, kept
    only if it is at least EXPERT_MARGIN below the network's own."""
    vals = {c: nll(arith(mv, lv, gv, c), tv) for c in weight_grid(2)}
    c = min(vals, key=vals.get)
    return c if vals[c] <= (1 - EXPERT_MARGIN) * vals[(0.0, 0.0)] else (0.0, 0.0)


def compare_expert(worlds: list[str], label: str, fit_best) -> None:
    """For each world: ``fit_best(train, valid, queries_valid, true_valid) -> (model, selected)``, then
    MRR / bayes of lca, the candidate, and each network mixed (with logreg) with either of them."""
    res = []
    for w in worlds:
        tr, va, te = split(w)
        qv, tv, _ = missing_one(va)
        qt, tt, _ = missing_one(te)
        b = np.load(f"{CACHE}/{w}-base.npz")
        ct = b["ct"]
        rb = (1 / realistic_rank(b["bt"], tt, ct)).mean()
        t0 = time.perf_counter()
        model, selected = fit_best(tr, va, qv, tv)
        dt = time.perf_counter() - t0
        ev_new, et_new = model.predict(qv), model.predict(qt)
        r = lambda p: (1 / realistic_rank(p, tt, ct)).mean() / rb
        out = {"lca": r(b["lt"]), label: r(et_new)}
        for net in ("link-ar", "link-ae"):
            n = np.load(f"{CACHE}/{w}-{net}.npz")
            for name, (ev, et) in (("lca", (b["lv"], b["lt"])), (label, (ev_new, et_new))):
                c = default_weights(n["mv"], ev, b["gv"], tv)
                out[f"{net}+{name}"] = r(arith(n["mt"], et, b["gt"], c))
        res.append((w, out))
        print(w, "sel", selected, f"{dt:.1f}s", " ".join(f"{k}:{v:.3f}" for k, v in out.items()), flush=True)
    print("median", " ".join(f"{k}:{st.median(o[k] for w, o in res if w != 'household'):.4f}" for k in res[0][1]))
