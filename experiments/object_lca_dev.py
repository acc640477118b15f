"""DEV prototype: an object-aware latent-class model. Each object has one component k (its object-level
roles ~ theta_k, shared by all its instances); each instance a state s | k (its instance-level roles ~ phi_s).
K, S and the smoothing chosen on the validation NLL; alone and in place of lca in the experts' mix, on
mix_cache_dev.py's cache. MRR / bayes, unfiltered missing-one.

    MIX_CACHE=/tmp/c .venv/bin/python experiments/object_lca_dev.py 0,1,2,3,4,5,6,7,8,9,household
"""
import sys
import numpy as np
from linkkb.reasoners.latent_class import LatentClass
from linkkb.reasoners.base import normalise_rows
from linkkb.reasoners.numpy_ops import known_mask
from mix_dev_common import compare_expert, nll

def lse(z, axis):
    m = z.max(axis, keepdims=True); return m + np.log(np.exp(z - m).sum(axis, keepdims=True))

class OLCA(LatentClass):
    def setup(self, K, S, alpha, restarts=3, iters=150, tol=1e-6):
        self.K, self.S, self.alpha, self.restarts, self.iters, self.tol = K, S, alpha, restarts, iters, tol
        lv = np.array([r.level == "object" for r in self.schema.roles])
        self.objv = lv[self.schema.value_role].astype(float)          # (V,) 1 for object-level values
        return self
    def _parts(self, x, theta, phi, absent):
        xo, xi = x * self.objv, x * (1 - self.objv)
        return self._log_lik(xo, theta, absent), self._log_lik(xi, phi, absent)   # (n,K), (n,S)
    def fit_em(self, train, seed):
        x = self._presence(train.rows); n = len(x)
        oids = train.object_ids; uniq, obj = np.unique(oids.astype(str), return_inverse=True); O = len(uniq)
        Og = np.zeros((O, n)); Og[obj, np.arange(n)] = 1.0                        # object x instance
        xo, xi = x * self.objv, x * (1 - self.objv)
        rpo = (xo @ self._role_of > 0).astype(float); rpi = (xi @ self._role_of > 0).astype(float)
        K, S = self.K, self.S
        fits = []
        for start in range(self.restarts):
            rng = np.random.default_rng([seed, K, S, start])
            r_ok = rng.dirichlet(np.ones(K), O); q = rng.dirichlet(np.ones(S), (n, K))   # q[i,k,s]
            prev = -np.inf
            for it in range(self.iters):
                # M step
                ri = r_ok[obj]                                                   # (n, K)
                pi = (r_ok.sum(0) + 1) / (O + K)
                _, theta = self._m_step(xo, rpo, ri, self.alpha)
                w_is = (ri[:, :, None] * q).sum(1)                               # (n, S)
                _, phi = self._m_step(xi, rpi, w_is, self.alpha)
                psi = (ri[:, :, None] * q).sum(0) + 0.5; psi /= psi.sum(1, keepdims=True)   # (K, S)
                # E step
                lo, li = self._log_lik(xo, theta, True), self._log_lik(xi, phi, True)      # (n,K), (n,S)
                z = np.log(psi)[None] + li[:, None, :]                          # (n, K, S)
                inst_k = lse(z, 2)[..., 0]                                       # (n, K)
                q = np.exp(z - inst_k[..., None])
                per_obj = Og @ (lo + inst_k)                                     # (O, K)
                zz = np.log(pi) + per_obj
                tot = lse(zz, 1); r_ok = np.exp(zz - tot); ll = float(tot.sum())
                if it >= 10 and abs(ll - prev) <= self.tol * abs(ll): break
                prev = ll
            fits.append((ll, pi, theta, psi, phi))
        self.fits = fits
        return self
    def predict(self, queries):
        x = known_mask(queries.known, self.schema.n_values).astype(np.float64)
        out = 0
        for ll, pi, theta, psi, phi in self.fits:                               # average of the restarts
            lo, li = self._log_lik(x * self.objv, theta, False), self._log_lik(x * (1 - self.objv), phi, False)
            z = np.log(pi)[None, :, None] + lo[:, :, None] + np.log(psi)[None] + li[:, None, :]   # (n,K,S)
            z = np.exp(z - z.reshape(len(x), -1).max(1)[:, None, None]); z /= z.sum((1, 2), keepdims=True)
            pk, ps = z.sum(2), z.sum(1)
            sc = pk @ theta * self.objv + ps @ phi * (1 - self.objv)
            out = out + normalise_rows(sc, queries, self.schema)
        return out / len(self.fits)

def fit_best(tr, va, qv, tv):
    """K, S and the smoothing chosen on the validation NLL."""
    best = None
    for K in (8, 16, 32, 64):
        for S in (2, 6):
            for a in (0.1, 0.5):
                M = OLCA(tr.schema).setup(K, S, a).fit_em(tr, 0)
                v = nll(M.predict(qv), tv)
                if best is None or v < best[0]:
                    best = (v, (K, S, a), M)
    return best[2], best[1]


compare_expert(sys.argv[1].split(","), "olca", fit_best)
