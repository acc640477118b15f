"""An object's own habits in the temporal reasoner: how its earlier reports move the static answer.

Why: objects have habits their class does not explain (my mug lives on my desk), and others have
none. :class:`linkkb.reasoners.temporal.Persistence` answers from the static reasoner's
distribution ``p`` of a role (given what is known of the object); its own earlier reports ``n(v)``
of the role then move that answer in one of two ways (config ``habits``):

``dirichlet``
    ``p <- (n + kappa p) / (sum n + kappa)``: a Dirichlet prior with mean ``p`` and ``kappa``
    pseudo-counts; ``kappa = 1e9`` is the static answer alone.

``home``
    the object may have a *home* value ``h`` it returns to with probability ``rho``:
    ``pi_o = rho [v = h] + (1 - rho) p``. ``h`` is a priori drawn from ``p``; ``rho`` is 0 with
    probability ``1 - w`` and else one of ``HOME_LEVELS`` (uniformly). The posterior of ``(rho, h)``
    given the counts is exact: ``P(rho, h | n) ∝ P(rho) p(h) (1 - rho)^N (1 + rho / ((1 - rho) p(h)))^n(h)``
    (the common factor ``prod p(v)^n(v)`` cancels), and the answer is
    ``(1 - sum_h r(h)) p + r`` with ``r(h) = E[rho [home = h] | n]``. ``w = 0`` is the static answer
    alone; one report says nothing about ``rho`` (every level explains it equally), several reports of
    one value say "habit".

The weight of each role (``kappa_r`` or ``w_r``) is fitted by maximum likelihood of the training
transitions on a grid, the rates fixed, so on data without habits the fit picks "static alone".
"""

from __future__ import annotations

import numpy as np

KAPPA_GRID = np.array([1.0, 3.0, 10.0, 30.0, 100.0, 1e9])          # 1e9: the static answer alone
HOME_GRID = np.array([0.0, 0.1, 0.25, 0.5, 0.75, 0.9])            # 0: the static answer alone
HOME_LEVELS = np.array([0.3, 0.6, 0.8, 0.9, 0.95])
CHUNK = 2048


def dirichlet(own: np.ndarray, dists: list[np.ndarray], kappa: np.ndarray) -> list[np.ndarray]:
    """Each of ``dists`` (rows ``(n, V)``) shrunk towards the counts ``own`` with ``kappa`` (n,)."""
    k = kappa[:, None]
    total = own.sum(1, keepdims=True)
    return [(own + k * p) / (total + k) for p in dists]


def home_shift(own: np.ndarray, p: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """``r(v) = E[rho [home = v] | own counts]`` (module docstring), rows ``(n, V)``; ``p`` is the
    static answer the home is drawn from, ``weight`` (n,) the prior probability of a habit."""
    out = np.zeros_like(p)
    lv = HOME_LEVELS[None, :, None]
    for lo in range(0, len(p), CHUNK):
        sl = slice(lo, lo + CHUNK)
        n, q, w = own[sl], np.maximum(p[sl], 1e-300), weight[sl]
        with np.errstate(divide="ignore", over="ignore", under="ignore"):
            log_w = np.log(w / len(HOME_LEVELS))[:, None, None]
            log_post = (log_w + np.log(q)[:, None, :] + (n.sum(1)[:, None, None] * np.log1p(-lv))
                        + n[:, None, :] * np.log1p(lv / ((1 - lv) * q[:, None, :])))        # (n, L, V)
            log_post = np.where(p[sl][:, None, :] > 0, log_post, -np.inf)
            log_none = np.log1p(-w)
            top = np.maximum(log_post.max((1, 2)), log_none)
            top = np.where(np.isfinite(top), top, 0.0)
            post = np.exp(log_post - top[:, None, None])
            z = np.exp(log_none - top) + post.sum((1, 2))
        out[sl] = (post * lv).sum(1) / z[:, None]
    return out


def home(own: np.ndarray, dists: list[np.ndarray], weight: np.ndarray, reference: np.ndarray) -> list[np.ndarray]:
    """Each of ``dists`` moved towards the object's home: ``(1 - sum r) p + r``, ``r`` from ``reference``."""
    r = home_shift(own, reference, weight)
    keep = 1.0 - r.sum(1, keepdims=True)
    return [keep * p + r for p in dists]
