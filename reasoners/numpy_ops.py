"""numpy primitives of the answer path: the eval-mode layers of the torch modules, written out, and
the set encodings the reasoners share. A leaf module: it imports nothing of the reasoners, so every
reasoner (and a plugin's numpy answerer) can build on it."""

from __future__ import annotations

import contextlib
import math

import numpy as np

from linkkb.ontology import QueryBatch

Weights = dict[str, np.ndarray]
_BLAS = None             # threadpoolctl's controller, found once per process


def blas_threads(threads: int) -> contextlib.AbstractContextManager:
    """Run numpy's BLAS with ``threads`` threads (0: as it is), as ``training.num_threads`` does for
    torch (the reasoners' ``threads`` config): on a shared small machine OpenBLAS's own threads make
    the small batches of an answer many times slower than one thread."""
    global _BLAS
    if threads <= 0:
        return contextlib.nullcontext()
    if _BLAS is None:
        from threadpoolctl import ThreadpoolController

        _BLAS = ThreadpoolController().select(user_api="blas")
    if all(lib.num_threads == threads for lib in _BLAS.lib_controllers):
        return contextlib.nullcontext()      # already so (OMP_NUM_THREADS=1): nothing to set and restore
    return _BLAS.limit(limits=threads, user_api="blas")


# ---- layers (eval mode: dropout is the identity, batch norm uses its running statistics) ------------
def linear(W: Weights, name: str, x: np.ndarray) -> np.ndarray:
    """nn.Linear: x W^T + b."""
    return x @ W[f"{name}.weight"].T + W[f"{name}.bias"]


def layer_norm(W: Weights, name: str, x: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """nn.LayerNorm over the last axis."""
    mu = x.mean(-1, keepdims=True)
    var = ((x - mu) ** 2).mean(-1, keepdims=True)
    return (x - mu) / np.sqrt(var + eps) * W[f"{name}.weight"] + W[f"{name}.bias"]


def batch_norm(W: Weights, name: str, x: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """nn.BatchNorm1d in eval mode."""
    return (x - W[f"{name}.running_mean"]) / np.sqrt(W[f"{name}.running_var"] + eps) * W[f"{name}.weight"] \
        + W[f"{name}.bias"]


def softmax(z: np.ndarray, axis: int = -1) -> np.ndarray:
    """Softmax along ``axis``, shifted by the maximum for stability."""
    e = np.exp(z - z.max(axis, keepdims=True))
    return e / e.sum(axis, keepdims=True)


def _shifted_candidates(z: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """(n, V) logits less each row's largest candidate logit, -inf outside the candidates."""
    z = np.where(cand, z, -np.inf)
    return z - np.where(cand.any(1), z.max(1, initial=-np.inf), 0.0)[:, None]


def candidate_softmax(z: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """(n, V) softmax of each row's logits over its candidates (``cand``, bool): zero elsewhere, and
    a zero row where a query has no candidate. What a reasoner's ``predict`` returns."""
    e = np.where(cand, np.exp(_shifted_candidates(z, cand)), 0.0)
    total = e.sum(1, keepdims=True)
    return e / np.where(total > 0, total, 1.0)


def candidate_log_softmax(z: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """(n, V) log of :func:`candidate_softmax`, computed without underflow (-inf outside the candidates)."""
    z = _shifted_candidates(z, cand)
    return z - np.log(np.exp(z).sum(1, keepdims=True))


def log_sigmoid(z: np.ndarray) -> np.ndarray:
    return -np.logaddexp(0.0, -z).astype(z.dtype)


def block(W: Weights, name: str, n_heads: int, x_q: np.ndarray, tokens: np.ndarray, visible: np.ndarray,
          extra: np.ndarray, kv: "tuple[np.ndarray, np.ndarray] | None" = None) -> tuple[np.ndarray, np.ndarray]:
    """``torch_util.Block`` for one query position per row: ``x_q`` (N, d) attends to the visible
    rows of ``tokens`` (V, d) (``visible`` (N, V) bool) and to one extra key ``extra`` (N or 1, d).
    ``kv``: ``linear(W, name.kv, tokens)`` and ``linear(W, name.kv, extra)`` where the caller keeps
    them (they depend only on the weights when ``tokens`` and ``extra`` do). Returns the layer's
    output (N, d) and the attention averaged over heads (N, V + 1)."""
    N, d = x_q.shape
    H, dh, V = n_heads, d // n_heads, tokens.shape[0]
    kv_t, kv_e = kv if kv is not None else (linear(W, f"{name}.kv", tokens), linear(W, f"{name}.kv", extra))
    q = linear(W, f"{name}.q", x_q).reshape(N, H, dh).transpose(1, 0, 2) / math.sqrt(dh)      # (H, N, dh)
    k_t, v_t = kv_t.reshape(V, 2, H, dh).transpose(1, 2, 0, 3)                                # 2 x (H, V, dh)
    kv_x = np.broadcast_to(kv_e, (N, 2 * d))
    k_x, v_x = kv_x.reshape(N, 2, H, dh).transpose(1, 2, 0, 3)                                # 2 x (H, N, dh)
    s_t = np.where(visible[None], q @ k_t.transpose(0, 2, 1), -np.inf)                         # (H, N, V)
    s_x = (q * k_x).sum(-1, keepdims=True)                                                     # (H, N, 1)
    att = softmax(np.concatenate([s_t, s_x], -1))                                              # (H, N, V+1)
    y = att[..., :V] @ v_t + att[..., V:] * v_x                                                # (H, N, dh)
    y = y.transpose(1, 0, 2).reshape(N, d)
    x = layer_norm(W, f"{name}.ln1", x_q + linear(W, f"{name}.o", y))                         # post-norm
    f = linear(W, f"{name}.ff2", np.maximum(linear(W, f"{name}.ff1", x), 0.0))                 # ReLU FF
    return layer_norm(W, f"{name}.ln2", x + f), att.mean(0)


def known_mask(known: np.ndarray, n_values: int) -> np.ndarray:
    """(n, L) value ids padded with -1 -> (n, V) bool set membership (as ``torch_util.known_mask``)."""
    mask = np.zeros((known.shape[0], n_values), dtype=bool)
    rows, cols = np.nonzero(known >= 0)
    mask[rows, known[rows, cols]] = True
    return mask


def known_columns(att: np.ndarray, queries: QueryBatch) -> np.ndarray:
    """(n, V + extra) attention over value ids -> (n, L) over ``queries.known`` (padding: 0)."""
    ids = np.where(queries.known >= 0, queries.known, 0)
    return np.where(queries.known >= 0, np.take_along_axis(att, ids, axis=1), 0.0)
