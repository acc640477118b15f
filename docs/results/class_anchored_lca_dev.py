"""DEV prototype: lca whose components are anchored to the class role's values (m per class, m and
the smoothing chosen on the validation NLL), alone and in place of lca in the experts' mix (the default
rule, with logreg), on mix_cache_dev.py's cache. MRR / bayes, unfiltered missing-one.

    MIX_CACHE=/tmp/c .venv/bin/python docs/results/class_anchored_lca_dev.py 0,1,2,3,4,5,6,7,8,9,household
"""
import sys, os, itertools, statistics as st
import numpy as np
from linkkb.ontology.worlds import generate_world
from linkkb.sources import load_dataset
from linkkb.reasoners.latent_class import LatentClass
from linkkb.reasoners.simple import class_role_id
from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
C = os.environ.get("MIX_CACHE", "/tmp/linkkb-mix-cache")

class CLCA(LatentClass):
    def __init__(self, schema, per_class=2, **cfg):
        super().__init__(schema, **cfg); self.per_class = per_class
        r = class_role_id(schema, "class"); self._cvals = np.flatnonzero(schema.value_role == r)
    def _em(self, x, k, alpha, seed):
        c = self.config
        role_present = (x @ self._role_of > 0).astype(float)
        cv = self._cvals; m = self.per_class; K = m * len(cv)
        owner = np.repeat(np.arange(len(cv)), m)                     # class index of each component
        xc = x[:, cv]                                                 # (n, n_classes) class presence
        has = xc.sum(1) > 0
        fits = []
        for start in range(int(c["restarts"])):
            rng = np.random.default_rng([seed, K, start])
            resp = rng.dirichlet(np.ones(K), len(x))
            mask = np.where(has[:, None], xc[:, owner], 1.0)
            resp = resp * mask; resp /= resp.sum(1, keepdims=True)
            prev = -np.inf
            for it in range(int(c["max_iter"])):
                pi, table = self._m_step(x, role_present, resp, alpha)
                z = np.log(pi) + self._log_lik(x, table, absent=True)
                top = z.max(1, keepdims=True); w = np.exp(z - top); total = w.sum(1, keepdims=True)
                ll = float((top + np.log(total)).sum()); resp = w / total
                if it >= 10 and abs(ll - prev) <= float(c["tol"]) * abs(ll): break
                prev = ll
            fits.append((ll, pi, table))
        return (float(np.mean([f[0] for f in fits])), np.concatenate([f[1] for f in fits]) / len(fits),
                np.concatenate([f[2] for f in fits]))

def nll(p, t): return float(-np.log(np.maximum(p[np.arange(len(t)), t], 1e-12)).mean())
def grid(mx): return [(a/10, b/10) for a in range(11) for b in range(11) if a + b <= mx*10 + 1e-9]
res = []
for w in sys.argv[1].split(","):
    tr, va, te = load_dataset().split(0) if w == "household" else generate_world(int(w)).split(seed=0)
    sc = tr.schema; qv, tv, _ = missing_one(va); qt, tt, _ = missing_one(te)
    b = np.load(f"{C}/{w}-base.npz"); ct = b["ct"]; rb = (1/realistic_rank(b["bt"], tt, ct)).mean()
    # choose per_class and alpha on valid NLL
    best = None
    for m in (1, 2, 4):
        for a in (0.1, 0.5):
            M = CLCA(sc, per_class=m, search={}, alpha=a).fit(tr, va, seed=0)
            v = nll(M.predict(qv), tv)
            if best is None or v < best[0]: best = (v, m, a, M)
    M = best[3]; cv_, ct_ = M.predict(qv), M.predict(qt)
    r = lambda p: (1/realistic_rank(p, tt, ct)).mean()/rb
    out = {"lca": r(b["lt"]), "clca": r(ct_)}
    for net in ("link-ar", "link-ae"):
        n = np.load(f"{C}/{w}-{net}.npz"); mv, mt = n["mv"], n["mt"]
        for name, (ev, et) in (("lca", (b["lv"], b["lt"])), ("clca", (cv_, ct_))):
            vals = {c: nll((1-c[0]-c[1])*mv + c[0]*ev + c[1]*b["gv"], tv) for c in grid(0.8)}
            c = min(vals, key=vals.get); c = c if vals[c] <= 0.995*vals[(0.0,0.0)] else (0.0,0.0)
            out[f"{net}+{name}"] = r((1-c[0]-c[1])*mt + c[0]*et + c[1]*b["gt"])
    res.append((w, out)); print(w, "sel", best[1:3], " ".join(f"{k}:{v:.3f}" for k, v in out.items()), flush=True)
keys = list(res[0][1])
print("median", " ".join(f"{k}:{st.median(o[k] for w, o in res if w != 'household'):.4f}" for k in keys))
