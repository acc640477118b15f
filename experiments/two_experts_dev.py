"""DEV, offline: the network alone, + lca (the 0.5% margin rule), + lca + logreg (weights on a 0.1 grid,
together <= 0.8, lowest validation NLL, the same margin). Unfiltered missing-one MRR / bayes.

    .venv/bin/python experiments/two_experts_dev.py 0,1,2,3,4
"""
import sys, statistics as st, itertools
import numpy as np, torch
torch.set_num_threads(1)
from linkkb.ontology.generators.family import generate_world
from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
from linkkb.reasoners.registry import create
def nll(p, t): return float(-np.log(np.maximum(p[np.arange(len(t)), t], 1e-12)).mean())
seeds = [int(s) for s in sys.argv[1].split(",")]
grid = [(a/10, b/10) for a in range(9) for b in range(9) if a + b <= 8]
res = {}
for s in seeds:
    tr, va, te = generate_world(s).split(seed=0)
    sc = tr.schema
    qv, tv, _ = missing_one(va); qt, tt, _ = missing_one(te); ct = candidate_mask(sc, qt)
    pb = create("bayes", sc).fit(tr, va).predict(qt); rb = (1/realistic_rank(pb, tt, ct)).mean()
    L = create("lca", sc).fit(tr, va); G = create("logreg", sc).fit(tr, va, seed=0)
    lv, lt, gv, gt = L.predict(qv), L.predict(qt), G.predict(qv), G.predict(qt)
    for n in ("link-ae", "link-ar"):
        m = create(n, sc, expert=False).fit(tr, va, seed=0)
        mv, mt = m.predict(qv), m.predict(qt)
        def pick(cands):
            vals = {c: nll((1-c[0]-c[1])*mv + c[0]*lv + c[1]*gv, tv) for c in cands}
            c = min(vals, key=vals.get)
            return c if vals[c] <= 0.995 * vals[(0.0, 0.0)] else (0.0, 0.0)
        one = pick([(a/10, 0.0) for a in range(9)]); two = pick(grid)
        r = lambda c: (1/realistic_rank((1-c[0]-c[1])*mt + c[0]*lt + c[1]*gt, tt, ct)).mean()/rb
        res.setdefault(n, []).append((r((0.0, 0.0)), r(one), r(two), (1/realistic_rank(gt, tt, ct)).mean()/rb))
        print(f"world-{s} {n} alone {res[n][-1][0]:.3f} +lca {res[n][-1][1]:.3f} {one} +lca+logreg {res[n][-1][2]:.3f} {two} logreg {res[n][-1][3]:.3f}", flush=True)
for n, v in res.items():
    print(n, "median alone/+lca/+both/logreg", [round(st.median(x[i] for x in v), 4) for i in range(4)],
          "below logreg", [sum(x[i] < x[3] for x in v) for i in range(3)])
