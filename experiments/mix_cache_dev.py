"""DEV, offline (for mix_rules_dev.py, role_kind_dev.py): cache each DEV world's valid/test probabilities of a network (expert=False), lca, logreg, bayes.

    MIX_CACHE=/tmp/c .venv/bin/python experiments/mix_cache_dev.py 0,1,2,3,4,household link-ar,link-ae
"""
import sys, os
import numpy as np, torch
torch.set_num_threads(1)
from linkkb.reasoners.metrics import candidate_mask, missing_one
from linkkb.reasoners.registry import create
from mix_dev_common import CACHE as out, split
worlds = sys.argv[1].split(","); nets = sys.argv[2].split(",")
os.makedirs(out, exist_ok=True)
for w in worlds:
    tr, va, te = split(w)
    sc = tr.schema
    qv, tv, _ = missing_one(va); qt, tt, _ = missing_one(te)
    f = f"{out}/{w}-base.npz"
    if not os.path.exists(f):
        L = create("lca", sc).fit(tr, va); G = create("logreg", sc).fit(tr, va, seed=0)
        B = create("bayes", sc).fit(tr, va)
        np.savez(f, tv=tv, tt=tt, rv=sc.value_role[tv], rt=sc.value_role[tt], ct=candidate_mask(sc, qt),
                 lv=L.predict(qv), lt=L.predict(qt), gv=G.predict(qv), gt=G.predict(qt), bt=B.predict(qt))
    for n in nets:
        f = f"{out}/{w}-{n}.npz"
        if os.path.exists(f): continue
        m = create(n, sc, expert=False).fit(tr, va, seed=0)
        np.savez(f, mv=m.predict(qv), mt=m.predict(qt))
        print(w, n, "done", flush=True)
