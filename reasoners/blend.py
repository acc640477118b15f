"""Per-role mixture weights over several reasoners' answers, fitted on validation for the NLL.

``p(v | q) = sum_k w[role(q), k] p_k(v | q)``: a convex mixture of distributions is a distribution,
so the blend keeps every reasoner's contract. The weights of each target role maximise the
validation log-likelihood of the true values (EM, which is exact for mixture weights: the objective
is concave in ``w``), shrunk towards the weights fitted over all roles with ``SHRINK`` pseudo-queries,
so a role with few validation queries keeps near the global blend. ``crossfit`` scores the blend
honestly: weights fitted on half of the validation objects answer the other half, and back.
"""

from __future__ import annotations

import numpy as np

SHRINK = 50.0          # pseudo-queries pulling a role's weights towards the global ones
EM_STEPS = 200
FLOOR = 1e-12


def em_weights(p_true: np.ndarray, prior: np.ndarray | None = None, strength: float = 0.0) -> np.ndarray:
    """Mixture weights (K,) maximising ``sum_q log sum_k w_k p_true[q, k]`` (+ a Dirichlet-like pull of
    ``strength`` pseudo-queries towards ``prior``), by EM from the uniform weights."""
    n, k = p_true.shape
    w = np.full(k, 1.0 / k)
    if n == 0:
        return prior.copy() if prior is not None else w
    p = np.maximum(p_true, FLOOR)
    for _ in range(EM_STEPS):
        r = p * w
        r /= r.sum(1, keepdims=True)
        new = r.sum(0) + (strength * prior if prior is not None else 0.0)
        new /= new.sum()
        if np.abs(new - w).max() < 1e-7:
            w = new
            break
        w = new
    return w


def role_weights(p_true: np.ndarray, roles: np.ndarray, n_roles: int) -> np.ndarray:
    """(n_roles, K) weights: each role's own EM fit shrunk towards the fit over all queries."""
    g = em_weights(p_true)
    out = np.tile(g, (n_roles, 1))
    for r in np.unique(roles):
        sel = roles == r
        out[r] = em_weights(p_true[sel], g, SHRINK)
    return out


def apply(probs: list[np.ndarray], roles: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The blend of full answer matrices ``probs`` (each (n, V)) with per-role ``weights``."""
    w = weights[roles]                                         # (n, K)
    out = np.zeros_like(probs[0])
    for k, p in enumerate(probs):
        if np.any(w[:, k] > 0):
            out += w[:, k:k + 1] * p
    return out


def crossfit(probs: list[np.ndarray], true: np.ndarray, roles: np.ndarray, objects: np.ndarray, n_roles: int,
             seed: int) -> np.ndarray:
    """The blend's answers on validation queries, each answered by weights fitted on the other half
    of the validation objects (2 folds by object)."""
    uniq = np.array(sorted(set(objects.tolist())), dtype=object)
    rng = np.random.default_rng([seed, 0xB1E])
    half = set(uniq[rng.permutation(len(uniq))[: len(uniq) // 2]].tolist())
    fold = np.array([o in half for o in objects])
    rows = np.arange(len(true))
    p_true = np.stack([p[rows, true] for p in probs], axis=1)
    out = np.zeros_like(probs[0])
    for f in (True, False):
        fit, use = fold != f, fold == f
        if not fit.any() or not use.any():
            continue
        w = role_weights(p_true[fit], roles[fit], n_roles)
        out[use] = apply([p[use] for p in probs], roles[use], w)
    if not fold.any() or fold.all():                           # one object: no honest split, fit on all
        out = apply(probs, roles, role_weights(p_true, roles, n_roles))
    return out
