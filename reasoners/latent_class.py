"""lca: a latent-class model of the observations, fitted by EM; components and smoothing chosen on validation.

Why: the networks learn ``p(target | knowns)`` for every target at once from few hundred objects, and
on a world with one or two objects per class they have little to go on. A latent-class model (a
finite mixture of independent role distributions, the classic model of categorical survey data)
spends its parameters differently: each component ``k`` is a prototype ("a dry glass cup on a
shelf"), and any query is answered by the same joint

    p(x) = sum_k pi_k  prod_{single-valued r observed} theta_k,r[x_r]
                       prod_{multi-valued r observed} prod_{v in r} phi_k,v^[v in x] (1 - phi_k,v)^[v not in x]

    p(v | knowns) ∝ sum_k pi_k p(knowns | k) theta_k,t[v]        (phi_k,v for a multi-valued target)

A role missing from an observation is simply not evidence (missing at random). A multi-valued known
counts only as "present" at query time (a query rarely says which values are absent). Training is
EM: responsibilities ``q(k | x_n)`` (E), then counts with a symmetric Dirichlet ``alpha`` on each
role's table and a Beta prior on each presence probability (M), from ``restarts`` random starts,
until the log-likelihood changes by less than ``tol`` relatively; the restarts' mixtures are then
averaged into one (``combine="average"``; ``"best"`` keeps the best training likelihood).
``components`` and ``alpha`` are chosen on the validation missing-one NLL (the grid in ``search``).

It needs no torch and trains in seconds. It is blind to what a mixture of its size cannot hold
(fine-grained interactions need many components, and few data choose few), so it is strongest
where the data are scarce; ``link-ae`` / ``link-ar`` mix it in as an expert (``reasoners/experts.py``).
On the DEV worlds: experiments/latent-class-dev.md.
"""

from __future__ import annotations

import itertools
import time
from typing import Any

import numpy as np

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema

from . import cards
from .base import Reasoner, normalise_rows, split_off_valid
from .metrics import missing_one
from .numpy_ops import known_mask


class LatentClass(Reasoner):
    """A finite mixture of independent role distributions (latent-class analysis), EM-fitted."""

    card = cards.LCA                  # name, description, settings (configs.LatentClassConfig)

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        if self.config["combine"] not in ("best", "average"):
            raise ModelError(f"{self.name}: combine must be 'best' or 'average', not {self.config['combine']!r}")
        bad = set(self.config["search"]) - {"components", "alpha"}
        if bad:
            raise ModelError(f"{self.name}: search over unknown config keys {sorted(bad)}; valid: alpha, components")
        self._role_of = np.eye(schema.n_roles)[schema.value_role]             # (V, R) one-hot
        self._multi = np.array([r.multi_valued for r in schema.roles])[schema.value_role]   # (V,)

    # ---- the model ----------------------------------------------------------------------------------
    def _presence(self, rows: list[np.ndarray]) -> np.ndarray:
        """(n, V) 0/1 of the values each training row holds."""
        x = np.zeros((len(rows), self.schema.n_values))
        x[np.repeat(np.arange(len(rows)), [len(r) for r in rows]), np.concatenate(rows + [np.zeros(0, int)])] = 1.0
        return x

    def _log_lik(self, x: np.ndarray, table: np.ndarray, absent: bool) -> np.ndarray:
        """(n, K) log p(x_n | k). ``absent``: a multi-valued role that is present also says which of
        its values are not (training rows); else only presence counts (queries)."""
        m = self._multi
        ll = x @ np.log(table).T                                           # each present value's log p
        if absent and m.any():
            log_q = np.log1p(-table[:, m])                                     # (K, Vm)
            role_present = (x @ self._role_of > 0).astype(float)               # (n, R)
            ll += role_present @ (self._role_of[m].T @ log_q.T) - x[:, m] @ log_q.T
        return ll

    def _m_step(self, x: np.ndarray, role_present: np.ndarray, resp: np.ndarray, alpha: float
                ) -> tuple[np.ndarray, np.ndarray]:
        nk = resp.sum(0)
        pi = (nk + 1.0) / (nk.sum() + len(nk))
        counts, seen = resp.T @ x, (resp.T @ role_present)[:, self.schema.value_role]   # (K, V) each
        k_role = self._role_of.sum(0)[self.schema.value_role]                 # values of each value's role
        single = (counts + alpha) / (seen + alpha * k_role)
        multi = np.clip((counts + 0.1 * alpha) / (seen + alpha), 1e-6, 1 - 1e-6)   # Beta(0.1a, 0.9a)
        return pi, np.where(self._multi[None, :], multi, single)

    def _em(self, x: np.ndarray, k: int, alpha: float, seed: int) -> tuple[float, np.ndarray, np.ndarray]:
        c = self.config
        role_present = (x @ self._role_of > 0).astype(float)
        fits: list[tuple[float, np.ndarray, np.ndarray]] = []
        for start in range(int(c["restarts"])):
            rng = np.random.default_rng([seed, k, start])
            resp = rng.dirichlet(np.ones(k), len(x))
            prev = -np.inf
            for it in range(int(c["max_iter"])):
                pi, table = self._m_step(x, role_present, resp, alpha)
                z = np.log(pi) + self._log_lik(x, table, absent=True)
                top = z.max(1, keepdims=True)
                w = np.exp(z - top)
                total = w.sum(1, keepdims=True)
                ll = float((top + np.log(total)).sum())
                resp = w / total
                if it >= 10 and abs(ll - prev) <= float(c["tol"]) * abs(ll):   # the smoothing can dip
                    break                                                      # the likelihood early
                prev = ll
            fits.append((ll, pi, table))
        if c["combine"] == "average":         # a mixture of the restarts' mixtures: pi / restarts each
            return (float(np.mean([f[0] for f in fits])), np.concatenate([f[1] for f in fits]) / len(fits),
                    np.concatenate([f[2] for f in fits]))
        return max(fits, key=lambda f: f[0])

    def _scores(self, queries: QueryBatch, pi: np.ndarray, table: np.ndarray) -> np.ndarray:
        x = known_mask(queries.known, self.schema.n_values).astype(np.float64)
        z = np.log(pi) + self._log_lik(x, table, absent=False)
        w = np.exp(z - z.max(1, keepdims=True))
        return (w / w.sum(1, keepdims=True)) @ table

    # ---- learning and answering ----------------------------------------------------------------------
    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "LatentClass":
        t0 = time.perf_counter()
        if len(train) == 0:
            raise ModelError(f"{self.name}: no training observations")
        if valid is None or len(valid) == 0:
            train, valid = split_off_valid(train, seed)
        c = self.config
        x = self._presence(train.rows)
        grid = c["search"]
        keys = list(grid)
        cands = [dict(zip(keys, vals)) for vals in itertools.product(*(grid[k] for k in keys))] or [{}]
        queries, true, _ = missing_one(valid)
        log = []
        best: tuple[float, dict, np.ndarray, np.ndarray] | None = None
        iterator = cands
        if progress:
            from tqdm import tqdm
            iterator = tqdm(cands, desc=self.name, leave=False)
        for cand in iterator:
            cfg = {**c, **cand}
            k = max(1, min(int(cfg["components"]), len(x)))
            _, pi, table = self._em(x, k, float(cfg["alpha"]), seed)
            p = normalise_rows(self._scores(queries, pi, table), queries, self.schema)
            nll = float(-np.log(np.maximum(p[np.arange(len(true)), true], 1e-12)).mean()) if len(true) else 0.0
            log.append({**cand, "valid_nll": round(nll, 5)})
            if best is None or nll < best[0]:
                best = (nll, cand, pi, table)
        assert best is not None
        nll, cand, self.pi, self.table = best
        self.config = {**c, **cand}
        self.fit_info = {"n_train": len(train), "valid_rows": len(valid), "selected": cand, "valid_nll": nll,
                         "components": len(self.pi), "search": log if len(cands) > 1 else [], "seed": seed,
                         "train_seconds": round(time.perf_counter() - t0, 3)}
        return self

    def predict(self, queries: QueryBatch) -> np.ndarray:
        if not hasattr(self, "table"):
            raise ModelError(f"{self.name}: call fit() (or load a model) before predict()")
        return normalise_rows(self._scores(queries, self.pi, self.table), queries, self.schema)

    def state(self) -> dict[str, np.ndarray]:
        if not hasattr(self, "table"):
            raise ModelError(f"{self.name}: nothing to save before fit()")
        return {"pi": self.pi, "table": self.table}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        pi, table = np.asarray(tensors["pi"], dtype=np.float64), np.asarray(tensors["table"], dtype=np.float64)
        if pi.ndim != 1 or table.shape != (len(pi), self.schema.n_values):
            raise ValueError(f"lca weights: pi {pi.shape} and table {table.shape} do not fit {self.schema.n_values} values")
        if not (np.all(np.isfinite(pi)) and np.all(np.isfinite(table)) and np.all(table > 0) and np.all(pi > 0)):
            raise ValueError("lca weights hold non-finite or non-positive probabilities")
        self.pi, self.table = pi, table
