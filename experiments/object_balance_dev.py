"""DEV: link-ae with object-balanced weights on the immutable (object-level) targets: each example of
object o with an immutable target weighs (mean instances per object) / (o's instances) ** POWER, so each
training object counts once for object-level relations. Against mix_cache_dev.py's link-ae (expert=False).

    MIX_CACHE=/tmp/c .venv/bin/python experiments/object_balance_dev.py 0,1,2,3,4,5,6,7,8,9,household 1            # network alone
    MIX_CACHE=/tmp/c .venv/bin/python experiments/object_balance_dev.py 0,1,2,3,4,5,6,7,8,9,household 1 experts e1
    MIX_CACHE=/tmp/c .venv/bin/python experiments/object_balance_dev.py 0,1,2,3,4,5,6,7,8,9,household 0 experts e0  # POWER 0: the default
"""
import sys, os, statistics as st
from collections import Counter
import numpy as np, torch
torch.set_num_threads(1)
from linkkb.ontology.generators.family import generate_world
from linkkb.io.sources import load_dataset
from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
from linkkb.reasoners.link_ae import LinkAE
from linkkb.reasoners import torch_util as tu
C = os.environ.get("MIX_CACHE", "/tmp/linkkb-mix-cache")
POWER = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
EXPERTS = len(sys.argv) > 3 and sys.argv[3] == "experts"
TAG = sys.argv[4] if len(sys.argv) > 4 else ""

class ObjW(LinkAE):
    name = "link-ae"
    def prepare(self, train):
        sch = train.schema; role = sch.value_role
        mut = np.array([r.mutable for r in sch.roles])
        n_o = Counter(train.object_ids.tolist()); mean = len(train) / len(n_o)
        groups = {}
        for row, oid in zip(train.rows, train.object_ids):
            values = row.tolist(); w_obj = (mean / n_o[oid]) ** POWER
            for j, v in enumerate(values):
                r = int(role[v]); key = (tuple(values[:j] + values[j + 1:]), r)
                hits = groups.setdefault(key, {})
                hits[v] = hits.get(v, 0.0) + (1.0 if mut[r] else w_obj)
        known = [np.array(k, dtype=np.int64) for k, _ in groups]
        target = np.array([r for _, r in groups], dtype=np.int64)
        V = sch.n_values
        self._known = tu.known_mask(tu.pad_rows(known, -1), V); self._target = torch.from_numpy(target)
        y = torch.zeros(len(groups), V)
        for i, h in enumerate(groups.values()):
            y[i, list(h)] = torch.tensor(list(h.values()), dtype=torch.float32)
        self._multi_hot = y

res = []
for w in sys.argv[1].split(","):
    tr, va, te = load_dataset().split(0) if w == "household" else generate_world(int(w)).split(seed=0)
    sc = tr.schema; qt, tt, _ = missing_one(te); ct = candidate_mask(sc, qt)
    b = np.load(f"{C}/{w}-base.npz"); base = np.load(f"{C}/{w}-link-ae.npz")["mt"]
    rb = (1/realistic_rank(b["bt"], tt, ct)).mean()
    m = ObjW(sc, **({} if EXPERTS else {"expert": False})).fit(tr, va, seed=0); p = m.predict(qt)
    nll = lambda p: float(-np.log(np.maximum(p[np.arange(len(tt)), tt], 1e-12)).mean())
    r0, r1 = (1/realistic_rank(base, tt, ct)).mean()/rb, (1/realistic_rank(p, tt, ct)).mean()/rb
    res.append((r0, r1)); np.save(f'/tmp/objw-{TAG}-{w}.npy', p) if TAG else None; print(w, f"base {r0:.3f} objw {r1:.3f} nll {nll(base):.3f} -> {nll(p):.3f}", flush=True)
print("median base", round(st.median(x[0] for x in res if True), 4), "objw", round(st.median(x[1] for x in res), 4),
      "mean", round(st.mean(x[0] for x in res), 4), round(st.mean(x[1] for x in res), 4))
