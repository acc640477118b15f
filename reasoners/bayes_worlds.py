"""The exact posterior of a generated world (``linkkb.ontology.generators.family``), used by the ``bayes`` reasoner.

The world's docstring derives it; in short, for a situated instance of a new object::

    P(target, knowns) = sum_{c,z} P(c) P(z|c) prod_{object groups g} L_g(c,z)
                        * sum_s P(s|c,z) prod_{situation groups g} L_g(c,s)

where ``L_g`` is the likelihood of the group's reported values given the hub (label noise and
unobserved interaction parents summed out), and the target's group contributes its table over the
target's values instead. Everything is vectorised over a chunk of queries; the target role is
handled one role at a time (queries of one target share the group structure).

The answer is computed in the world's own value ids and mapped to the caller's schema by (role,
value) names (:mod:`linkkb.reasoners.bayes_exact`).
"""

from __future__ import annotations

import numpy as np

from linkkb.ontology import QueryBatch, Schema
from linkkb.ontology.generators.family import World

from .bayes_exact import ExactPosterior
from .bayes_exact import safe_log as _log


def _lse(x: np.ndarray, axis: int) -> np.ndarray:
    m = x.max(axis=axis, keepdims=True)
    return np.squeeze(m, axis) + np.log(np.exp(x - m).sum(axis))


class WorldPosterior(ExactPosterior):
    """Exact ``P(target value | knowns)`` of one generated world, in the ids of ``schema``."""

    def __init__(self, world: World, schema: Schema) -> None:
        super().__init__(world, schema, [g.roles[0] for g in world.groups if g.kind == "multi"])
        s = world.shape
        self.nc, self.nz, self.ns = s.n_classes, s.n_subtypes, s.n_states
        self._prepare()

    # ---- tables ---------------------------------------------------------------------------------
    def _prepare(self) -> None:
        w, nc, nz, ns = self.world, self.nc, self.nz, self.ns
        self.log_prior_obj = (_log(w.p_c)[:, None] + _log(w.p_z)).reshape(-1)          # [(c,z)]
        self.log_ps = _log(w.p_s)                                                         # [c, z, s]
        self.emit: dict[int, np.ndarray] = {}     # role -> [H, K] P(reported | hub) (base, class)
        for g in w.groups:
            H = nc * nz if g.level == "object" else nc * ns
            if g.kind == "class":
                (r,) = g.roles
                self.emit[r] = np.repeat(w.noise_matrix(r), nz, axis=0)                   # [(c,z), c']
            elif g.kind == "base":
                (r,) = g.roles
                self.emit[r] = (w.table[r] @ w.noise_matrix(r)).reshape(H, -1)
        self.presence = {g.roles[0]: w.table[g.roles[0]].reshape(
            nc * (nz if g.level == "object" else ns), -1) for g in w.groups if g.kind == "multi"}
        self.nonempty = {r: 1.0 - np.prod(1.0 - p, axis=1) for r, p in self.presence.items()}
        # interaction groups: parents' true tables [H, K], their noise channels, child [H, K1, K2, Kd]
        self.inter: dict[int, dict] = {}
        for gi, g in enumerate(w.groups):
            if g.kind not in ("sparse", "xor"):
                continue
            *parents, child = g.roles
            hub = (nc, nz) if g.level == "object" else (nc, ns)
            H = hub[0] * hub[1]
            A = [w.table[p].reshape(H, -1) for p in parents]
            N = [w.noise_matrix(p) for p in parents]
            if len(parents) == 1:
                A.append(np.ones((H, 1)))
                N.append(np.ones((1, 1)))
            child_obs = w.table[child] @ w.noise_matrix(child)                            # [h, x1, x2, d]
            # broadcast the child's hub axis (class at object level, state at situation level) to H
            if g.level == "object":
                M = np.repeat(child_obs, nz, axis=0)                                      # (c, z) order
            else:
                M = np.tile(child_obs, (nc, 1, 1, 1))                                     # (c, s) order
            self.inter[gi] = {"parents": parents, "child": child, "A": A, "N": N, "M": M}

    # ---- answering ------------------------------------------------------------------------------
    def _group_loglik(self, gi: int, obs: np.ndarray, multi: dict[int, np.ndarray]) -> np.ndarray:
        """(n, H) log-likelihood of the group's reported values given the hub."""
        w = self.world
        g = w.groups[gi]
        if g.kind in ("class", "base"):
            (r,) = g.roles
            o = obs[:, r]
            E = self.emit[r]
            L = np.where(o[:, None] >= 0, E[:, np.maximum(o, 0)].T, 1.0)
            return _log(L)
        if g.kind == "multi":
            (r,) = g.roles
            k = multi[r].astype(np.float64)
            return k @ _log(self.presence[r]).T - k.any(1, keepdims=True) * _log(self.nonempty[r])[None]
        a1, a2, Mc = self._inter_terms(gi, obs, with_child=True)
        return _log(np.einsum("nha,nhb,nhab->nh", a1, a2, Mc))

    def _inter_terms(self, gi: int, obs: np.ndarray, with_child: bool):
        t = self.inter[gi]
        n = len(obs)
        a = []
        for j in range(2):
            A, N = t["A"][j], t["N"][j]
            if j < len(t["parents"]):
                o = obs[:, t["parents"][j]]
                e = np.where(o[:, None] >= 0, N[:, np.maximum(o, 0)].T, 1.0)             # (n, K)
            else:
                e = np.ones((n, 1))
            a.append(A[None] * e[:, None, :])                                            # (n, H, K)
        if not with_child:
            return a[0], a[1], None
        o = obs[:, t["child"]]
        M = t["M"]
        Mc = np.where((o >= 0)[:, None, None, None], M.transpose(3, 0, 1, 2)[np.maximum(o, 0)], 1.0)
        return a[0], a[1], Mc

    def answer_chunk(self, batch: QueryBatch) -> np.ndarray:
        w = self.world
        nc, nz, ns = self.nc, self.nz, self.ns
        n = len(batch)
        obs, multi = self.evidence(batch)
        loglik = {gi: self._group_loglik(gi, obs, multi) for gi in range(len(w.groups))}
        out = np.zeros((n, self.schema.n_values))
        targets = self.role_map[batch.target]
        for tr in np.unique(targets):
            q = np.flatnonzero(targets == tr)
            gt = w.roles[int(tr)].group
            g = w.groups[gt]
            lo = self.log_prior_obj[None] + sum(loglik[gi][q] for gi, gg in enumerate(w.groups)
                                                if gg.level == "object" and gi != gt)
            ls = sum((loglik[gi][q] for gi, gg in enumerate(w.groups) if gg.level == "situation" and gi != gt),
                     np.zeros((len(q), nc * ns)))
            lo = lo.reshape(len(q), nc, nz)
            ls = ls.reshape(len(q), nc, 1, ns)
            if g.level == "object":
                logw = lo + _lse(self.log_ps[None] + ls, axis=3)                            # (q, c, z)
            else:
                # weight of the situation hub (c, s): sum_z P(c,z, object evidence) P(s | c, z)
                logw = _lse(lo[..., None] + self.log_ps[None], axis=2) + ls[:, :, 0, :]     # (q, c, s)
            logw = logw.reshape(len(q), -1)
            W = np.exp(logw - logw.max(1, keepdims=True))
            scores = self._target_scores(gt, int(tr), W, obs[q], {r: m[q] for r, m in multi.items()}, loglik, q)
            self.write_scores(out, q, batch, int(tr), scores)
        return out

    def _target_scores(self, gi: int, r: int, W: np.ndarray, obs: np.ndarray, multi: dict[int, np.ndarray],
                       loglik: dict[int, np.ndarray], q: np.ndarray) -> np.ndarray:
        """(q, K) P(target value, knowns) up to a per-query constant, given hub weights W (q, H)
        that hold every other group's evidence."""
        w = self.world
        g = w.groups[gi]
        if g.kind in ("class", "base"):
            return W @ self.emit[r]
        if g.kind == "multi":
            k = multi[r]
            # P(v present, K present | h) = p_v prod_K p / P(non-empty); known values are masked later
            Wl = W * np.exp(loglik[gi][q] - loglik[gi][q].max(1, keepdims=True))
            Wl = np.where(k.any(1, keepdims=True), Wl, W / self.nonempty[r][None])
            return Wl @ self.presence[r]
        t = self.inter[gi]
        obs = obs.copy()
        obs[:, r] = -1                         # the target's own report is what is asked
        a1, a2, Mc = self._inter_terms(gi, obs, with_child=True)
        if r == t["child"]:
            u = W[:, :, None, None] * a1[:, :, :, None] * a2[:, :, None, :]                  # (q, H, K1, K2)
            H = W.shape[1]
            return u.reshape(len(W), -1) @ t["M"].reshape(H * t["M"].shape[1] * t["M"].shape[2], -1)
        j = t["parents"].index(r)
        A, N = t["A"][j], t["N"][j]
        if j == 0:
            inner = np.einsum("nhb,nhab->nha", a2, Mc)                                      # (q, H, K1)
        else:
            inner = np.einsum("nha,nhab->nhb", a1, Mc)
        v = (W[:, :, None] * A[None] * inner).sum(1)                                        # (q, K true)
        return v @ N                                                                        # (q, K reported)
