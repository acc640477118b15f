"""DEV, offline: MRR / bayes per kind of target role (level, and base / class / multi-valued / the
parent or child of a sparse or xor interaction), pooled over worlds, from mix_cache_dev.py's cache.

    MIX_CACHE=/tmp/c .venv/bin/python experiments/role_kind_dev.py 0,1,2,3,4,5,6,7,8,9
"""
import os
import sys, numpy as np, statistics as st
from collections import defaultdict
from linkkb.ontology.generators.family import generate_world
from linkkb.reasoners.metrics import realistic_rank
C = os.environ.get("MIX_CACHE", "/tmp/linkkb-mix-cache")
agg = defaultdict(lambda: defaultdict(list))
for w in sys.argv[1].split(","):
    W = generate_world(int(w)); specs = W.specs if hasattr(W, "specs") else W.roles
    b = np.load(f"{C}/{w}-base.npz"); tt, rt, ct, bt = b["tt"], b["rt"], b["ct"], b["bt"]
    models = {"bayes": bt, "lca": b["lt"], "logreg": b["gt"]}
    for n in ("link-ar", "link-ae"):
        try: models[n] = np.load(f"{C}/{w}-{n}.npz")["mt"]
        except FileNotFoundError: pass
    rr = {k: 1/realistic_rank(p, tt, ct) for k, p in models.items()}
    for r in np.unique(rt):
        s = specs[r]; key = f"{s.level[:3]}-{s.kind}" + (f"-{W.groups[s.group].kind}" if s.kind in ("child","parent") else "")
        sel = rt == r
        for k in rr: agg[key][k].append((rr[k][sel].sum(), sel.sum()))
for key, d in sorted(agg.items()):
    tot = {k: sum(a for a,_ in v)/sum(n for _,n in v) for k, v in d.items()}
    print(f"{key:24s} n={sum(n for _,n in d['bayes']):6d} " + " ".join(f"{k}:{tot[k]/tot['bayes']:.3f}" for k in tot if k!="bayes"), f"bayesMRR {tot['bayes']:.3f}")
