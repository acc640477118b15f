"""DEV: logreg with its L2 search (default) against one fixed L2 and shorter patience, as link-ae's and
link-ar's expert. Test missing-one MRR (unfiltered, realistic rank) and fit seconds, split and training
seed 0, torch 1 thread. Output: experiments/expert-logreg-config-dev.txt.

    .venv/bin/python experiments/expert_logreg_config_dev.py
"""
import time, sys, numpy as np, torch, statistics as st
torch.set_num_threads(1)
from linkkb.ontology.generators.family import generate_world
from linkkb.io.sources import load_dataset
from linkkb.reasoners.registry import create
from linkkb.reasoners.metrics import missing_one, candidate_mask, realistic_rank
cfgs = {"default": {}, "fixed1e-5": {"search": {}, "l2": 1e-5}, "fixed1e-5-p3": {"search": {}, "l2": 1e-5, "patience": 3},
        "fixed1e-5-p4": {"search": {}, "l2": 1e-5, "patience": 4}}
res = {k: [] for k in cfgs}
for w in ["household"] + list(range(10)):
    tr, va, te = load_dataset().split(0) if w == "household" else generate_world(w).split(seed=0)
    q, t, _ = missing_one(te); ct = candidate_mask(tr.schema, q)
    line = [str(w)]
    for k, c in cfgs.items():
        tm = time.perf_counter(); m = create("logreg", tr.schema, **c).fit(tr, va, seed=0); dt = time.perf_counter() - tm
        mrr = (1/realistic_rank(m.predict(q), t, ct)).mean(); res[k].append((mrr, dt))
        line.append(f"{k} {mrr:.4f} {dt:.1f}s")
    print(" | ".join(line), flush=True)
for k, v in res.items():
    print(k, "mean MRR", round(st.mean(x[0] for x in v), 4), "total s", round(sum(x[1] for x in v), 1))
