"""DEV prototype: lca whose components are anchored to the class role's values (m per class, m and
the smoothing chosen on the validation NLL), alone and in place of lca in the experts' mix (the default
rule, with logreg), on mix_cache_dev.py's cache. MRR / bayes, unfiltered missing-one.

    MIX_CACHE=/tmp/c .venv/bin/python experiments/class_anchored_lca_dev.py 0,1,2,3,4,5,6,7,8,9,household
"""
import sys
import numpy as np
from linkkb.reasoners.latent_class import LatentClass
from linkkb.reasoners.simple import class_role_id
from mix_dev_common import compare_expert, nll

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

def fit_best(tr, va, qv, tv):
    """per_class and the smoothing chosen on the validation NLL."""
    best = None
    for m in (1, 2, 4):
        for a in (0.1, 0.5):
            M = CLCA(tr.schema, per_class=m, search={}, alpha=a).fit(tr, va, seed=0)
            v = nll(M.predict(qv), tv)
            if best is None or v < best[0]:
                best = (v, (m, a), M)
    return best[2], best[1]


compare_expert(sys.argv[1].split(","), "clca", fit_best)
