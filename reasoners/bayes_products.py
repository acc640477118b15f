"""The exact posterior of a product world (``linkkb.ontology.generators.products``), for ``bayes``.

Given the class, a product world's roles form a tree (each role has at most one parent role besides
the class), so for a situated instance of a new product::

    P(target, knowns) = sum_c P(c) prod_{reported r} applies_r(c) [class report | c]
                        * (message passing over the tree given c)

Upward pass, children first: a role's log-belief ``lam_r(x) = log e_r(x) + sum_children msg_u(x)``
(``e_r`` the noise channel's column of the reported value, ones when not known) and its message to
its parent ``msg_r(p) = log sum_x T_r[c, p, x] exp(lam_r(x))``; a multi-valued leaf sends
``sum_K log p_v - log P(non-empty)`` over its known values ``K``. Downward pass along the path from
the class to the target: the belief of each parent without the branch that leads to the target,
pushed through the child's table. The target's own report is what is asked, so its evidence is
left out and its reporting probability ``applies_t(c)`` enters the class weight. Vectorised over a
chunk of queries and the classes; the target role is handled one role at a time.

Answers are in the caller's schema: world value ids are mapped by (role, value) names
(:mod:`linkkb.reasoners.bayes_exact`).
"""

from __future__ import annotations

import numpy as np

from linkkb.ontology import QueryBatch, Schema
from linkkb.ontology.generators.products import ProductWorld

from .bayes_exact import ExactPosterior
from .bayes_exact import safe_log as _log


def _push(logb: np.ndarray, table: np.ndarray, up: bool) -> np.ndarray:
    """log of sum through ``table`` [c, p, x]: up (n,c,x) -> (n,c,p); down (n,c,p) -> (n,c,x)."""
    m = logb.max(axis=2, keepdims=True)
    e = np.exp(logb - m)
    out = np.einsum("cpx,ncx->ncp", table, e) if up else np.einsum("cpx,ncp->ncx", table, e)
    return _log(out) + m


class ProductPosterior(ExactPosterior):
    """Exact ``P(target value | knowns)`` of one product world, in the ids of ``schema``."""

    def __init__(self, world: ProductWorld, schema: Schema) -> None:
        w = world
        self.multi = [i for i, r in enumerate(w.roles) if r.kind == "multi"]
        super().__init__(world, schema, self.multi)
        self.children: dict[int, list[int]] = {i: [] for i in range(-1, len(w.roles))}
        for i, r in enumerate(w.roles[1:], start=1):
            self.children[r.parent].append(i)
        self.log_nonempty = {i: _log(1.0 - np.prod(1.0 - w.table[i], axis=2)) for i in self.multi}    # [c, p]
        self.log_presence = {i: _log(w.table[i]) for i in self.multi}
        self.log_applies = np.stack([_log(w.applies[i]) for i in range(len(w.roles))])            # [r, c]
        self.noise = [w.noise_matrix(i) for i in range(len(w.roles))]

    # ---- answering ------------------------------------------------------------------------------
    def answer_chunk(self, batch: QueryBatch) -> np.ndarray:
        obs, multi = self.evidence(batch)
        out = np.zeros((len(batch), self.schema.n_values))
        targets = self.role_map[batch.target]
        for tr in np.unique(targets).tolist():
            q = np.flatnonzero(targets == tr)
            o = obs[q].copy()
            o[:, tr] = -1                          # the target's own report is what is asked
            scores = self._target_scores(tr, o, {r: m[q] for r, m in multi.items()})
            self.write_scores(out, q, batch, tr, scores)
        return out

    def _upward(self, obs: np.ndarray, multi: dict[int, np.ndarray]) -> tuple[dict, dict]:
        """Log-evidence ``e[r]`` (n, c, K) and messages ``msg[r]`` (n, c, K_parent) of every role."""
        w = self.world
        n, nc = len(obs), w.shape.n_classes
        e: dict[int, np.ndarray] = {}
        msg: dict[int, np.ndarray] = {}
        for r in range(len(w.roles) - 1, 0, -1):           # children are listed after their parents
            spec = w.roles[r]
            if spec.kind == "multi":
                k = multi[r].astype(np.float64)
                msg[r] = (np.einsum("nv,cpv->ncp", k, self.log_presence[r])
                          - k.any(1)[:, None, None] * self.log_nonempty[r][None])
                continue
            o = obs[:, r]
            ev = np.where(o[:, None] >= 0, _log(self.noise[r][:, np.maximum(o, 0)].T), 0.0)     # (n, K)
            e[r] = np.broadcast_to(ev[:, None, :], (n, nc, spec.n_values))
            lam = e[r] + sum((msg[u] for u in self.children[r]), np.zeros((n, nc, spec.n_values)))
            msg[r] = _push(lam, w.table[r], up=True)
        return e, msg

    def _class_weight(self, obs: np.ndarray, multi: dict[int, np.ndarray], target: int) -> np.ndarray:
        """(n, c) log P(c) + the class report + the reporting probability of every reported role and
        of the asked one."""
        w = self.world
        reported = obs >= 0
        for r, m in multi.items():
            reported[:, r] = m.any(1)
        reported[:, target] = True
        lw = _log(w.p_c)[None] + reported.astype(np.float64) @ self.log_applies
        o = obs[:, 0]
        return lw + np.where(o[:, None] >= 0, _log(self.noise[0][:, np.maximum(o, 0)].T), 0.0)

    def _target_scores(self, t: int, obs: np.ndarray, multi: dict[int, np.ndarray]) -> np.ndarray:
        """(q, K) P(reported target value, knowns), up to a per-query constant."""
        w = self.world
        e, msg = self._upward(obs, multi)
        root = self._class_weight(obs, multi, t) + sum((msg[u][:, :, 0] for u in self.children[-1]), 0.0)
        if t == 0:
            b = root
            b = np.exp(b - b.max(1, keepdims=True))
            return b @ self.noise[0]
        path = [t]
        while w.roles[path[-1]].parent >= 0:
            path.append(w.roles[path[-1]].parent)
        path.reverse()                                     # a root child first, the target last
        # belief of the target's parent without the target's branch, (n, c, K_parent)
        belief = (root - msg[path[0]][:, :, 0])[:, :, None]
        for a, b in zip(path[:-1], path[1:]):
            pi = _push(belief, w.table[a], up=False)
            belief = pi + e[a] + sum((msg[u] for u in self.children[a]), 0.0) - msg[b]
        if w.roles[t].kind == "multi":
            k_any = multi[t].any(1)[:, None, None]
            g = belief + np.where(k_any, msg[t], -self.log_nonempty[t][None])
            g = np.exp(g - g.reshape(len(g), -1).max(1)[:, None, None])
            return np.einsum("ncp,cpv->nv", g, w.table[t])
        pi = _push(belief, w.table[t], up=False)
        b = pi + sum((msg[u] for u in self.children[t]), 0.0)
        b = np.exp(b - b.reshape(len(b), -1).max(1)[:, None, None]).sum(1)
        return b @ self.noise[t]
