"""Offline test: does a validated mixture of link-ae/link-ar + logreg (+ cooccur) beat each alone? DEV only."""
import sys, time, itertools, statistics, json
import numpy as np, torch
torch.set_num_threads(1)
from linkkb.ontology.generators.family import generate_world
from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
from linkkb.reasoners.registry import create

seeds = [int(s) for s in sys.argv[1].split(",")]
if any(s >= 100 for s in seeds):
    raise SystemExit("DEV worlds only (seeds 0-9); TEST figures come from benchmarks/worlds.py")
names = sys.argv[2].split(",")
out = {}
def score(p, true, cand):
    rr = 1.0 / realistic_rank(p, true, cand)
    nll = -np.log(np.maximum(p[np.arange(len(true)), true], 1e-12))
    return rr.mean(), nll.mean()
for s in seeds:
    tr, va, te = generate_world(s).split(seed=0)
    sch = tr.schema
    qv, tv, _ = missing_one(va); cv = candidate_mask(sch, qv)
    qt, tt, _ = missing_one(te); ct = candidate_mask(sch, qt)
    pb = create("bayes", sch).fit(tr, va, seed=0).predict(qt)
    mb, nb = score(pb, tt, ct)
    P = {}
    for n in names:
        t0 = time.perf_counter()
        m = create(n, sch).fit(tr, va, seed=0)
        P[n] = (m.predict(qv), m.predict(qt), time.perf_counter() - t0)
    row = {}
    for n in names:
        m_, n_ = score(P[n][1], tt, ct); row[n] = (m_ / mb, n_ / nb)
    # arithmetic mixture, weights on simplex grid step 0.1, chosen by valid NLL
    def mix(ps, w): return sum(wi * p for wi, p in zip(w, ps))
    grid = [w for w in itertools.product(np.arange(0, 1.01, 0.1), repeat=len(names)) if abs(sum(w) - 1) < 1e-6]
    best = min(grid, key=lambda w: score(mix([P[n][0] for n in names], w), tv, cv)[1])
    m_, n_ = score(mix([P[n][1] for n in names], best), tt, ct); row["mix"] = (m_ / mb, n_ / nb, best)
    # geometric mixture
    def geo(ps, w):
        z = sum(wi * np.log(np.maximum(p, 1e-12)) for wi, p in zip(w, ps))
        z = np.where(np.stack(ps).sum(0) > 0, z, -np.inf); z = z - z.max(1, keepdims=True)
        e = np.exp(z); return e / e.sum(1, keepdims=True)
    gg = [w for w in itertools.product(np.arange(0, 1.51, 0.25), repeat=len(names)) if sum(w) > 0]
    bestg = min(gg, key=lambda w: score(geo([P[n][0] for n in names], w), tv, cv)[1])
    m_, n_ = score(geo([P[n][1] for n in names], bestg), tt, ct); row["geo"] = (m_ / mb, n_ / nb, bestg)
    out[s] = row
    print(f"world-{s}", " ".join(f"{k}:{v[0]:.3f}/{v[1]:.2f}" for k, v in row.items()),
          "w", tuple(round(x, 2) for x in best), tuple(round(float(x), 2) for x in bestg),
          "t", " ".join(f"{P[n][2]:.0f}" for n in names), flush=True)
for k in list(out[seeds[0]].keys()):
    r = [out[s][k][0] for s in seeds]; nl = [out[s][k][1] for s in seeds]
    print(f"{k:8s} median {statistics.median(r):.3f} min {min(r):.3f} nll/bayes median {statistics.median(nl):.2f}")
