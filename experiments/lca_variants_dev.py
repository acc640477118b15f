"""lca variants on the DEV worlds 0-9 (unfiltered missing-one MRR / bayes, NLL / bayes).

    .venv/bin/python experiments/lca_variants_dev.py base,avg,avg5
"""
import sys, time, statistics as st, json
import numpy as np
from linkkb.ontology.generators.family import generate_world
from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
from linkkb.reasoners.registry import create
variants = {
  "base": {"combine": "best"},          # the best restart (the default before combine="average")
  "k256": {"combine": "best", "search": {"components": [8, 16, 32, 64, 128, 256], "alpha": [0.1, 0.5]}},
  "alpha5": {"combine": "best", "search": {"components": [8, 16, 32, 64, 128], "alpha": [0.05, 0.1, 0.25, 0.5, 1.0]}},
  "r1": {"combine": "best", "restarts": 1},
  "avg": {"combine": "average"},        # the default
  "avg5": {"combine": "average", "restarts": 5},
}
names = sys.argv[1].split(",")
res = {n: [] for n in names}
for s in range(10):
    tr, va, te = generate_world(s).split(seed=0)
    q, true, _ = missing_one(te); cand = candidate_mask(tr.schema, q)
    pb = create("bayes", tr.schema).fit(tr, va).predict(q); rb = (1/realistic_rank(pb, true, cand)).mean()
    nb = -np.log(pb[np.arange(len(true)), true]).mean()
    line = [f"world-{s}"]
    for n in names:
        t0 = time.perf_counter()
        m = create("lca", tr.schema, **variants[n]).fit(tr, va)
        p = m.predict(q)
        r = (1/realistic_rank(p, true, cand)).mean()/rb
        res[n].append(r)
        line.append(f"{n} {r:.3f} nll {-np.log(np.maximum(p[np.arange(len(true)), true],1e-12)).mean()/nb:.2f} {m.fit_info['selected']} {time.perf_counter()-t0:.0f}s")
    print(" | ".join(line), flush=True)
for n in names:
    print(n, "median", round(st.median(res[n]), 3), "min", round(min(res[n]), 3), "mean", round(np.mean(res[n]), 4))
