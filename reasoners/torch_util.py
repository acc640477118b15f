"""Shared pieces of the torch reasoners (the training loop itself is ``training.py``).

- ``Block``: one post-norm transformer layer written out nanoGPT-style (multi-head attention with an
  explicit boolean "may attend" mask, ReLU feed-forward). Queries and keys/values are separate
  inputs, which is all LINK-AR's two-stream attention needs, and LINK-AE asks only the query position.
- ``masked_examples`` / ``candidate_softmax_loss``: the 1-N missing-one examples of a dataset and
  the cross-entropy over a target role's candidates (LINK-AE and logreg).
- ``missing_one_eval``: the validation set as missing-one queries, scored with ``metrics.quick_mrr``.
- ``module_state`` / ``load_module_state``: weights <-> numpy arrays for safetensors.

Torch is imported here, so importing a torch reasoner module imports torch, and nothing else does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

from linkkb.ontology import Dataset, QueryBatch, Schema

from . import numpy_ops
from .base import split_off_valid  # noqa: F401  (re-exported: the torch reasoners import it from here)
from .metrics import candidate_mask, missing_one, realistic_rank, summarise


# ---- batching --------------------------------------------------------------------------------------
def minibatches(n: int, batch_size: int, rng: np.random.Generator | None) -> Iterator[np.ndarray]:
    """Index arrays of one epoch: shuffled by ``rng`` (or in order when None), last batch smaller."""
    order = rng.permutation(n) if rng is not None else np.arange(n)
    for start in range(0, n, batch_size):
        yield order[start:start + batch_size]


def pad_rows(rows: list[np.ndarray], pad: int, width: int | None = None) -> np.ndarray:
    """Stack int arrays of different lengths into (n, width), filled with ``pad``."""
    width = max([len(r) for r in rows] + [1]) if width is None else width
    out = np.full((len(rows), width), pad, dtype=np.int64)
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


# ---- the transformer layer ------------------------------------------------------------------------
def dropout(x: Tensor, p: float, training: bool) -> Tensor:
    """Inverted dropout, as ``F.dropout``, with a cheaper mask. Torch's CPU ``bernoulli_`` (what
    ``F.dropout`` uses) draws one number per element and was a quarter of LINK-AR's training step;
    here one 64-bit draw gives 8 bytes, each byte's low 7 bits a uniform 0..127 (``random_`` on int64
    leaves the top bit 0), so the rate is ``p`` rounded to 1/128 (0.3 -> 0.297) and the mask costs
    about a third (``benchmarks/train_step.py``). Draws from torch's generator: seeded fits stay
    deterministic."""
    if not training or p <= 0.0:
        return x
    k, n = round(128 * p), x.numel()
    if k >= 128:
        return torch.zeros_like(x)
    r = torch.empty(-(-n // 8), dtype=torch.int64).random_().view(torch.uint8)[:n].view(x.shape)
    return x * r.bitwise_and_(127).ge_(k).to(x.dtype).mul_(128.0 / (128 - k))


class Block(nn.Module):
    """One post-norm transformer encoder layer (as ``nn.TransformerEncoderLayer(norm_first=False,
    activation="relu")``) whose keys are a SET of tokens, written as attention over the vocabulary.

    In LINK the input of a known pair is ``E_value[v] + E_role[role(v)]``: a function of the value id
    alone, and a value occurs at most once in an observation. So the known pairs are a set of rows of
    the token table ``T = E_value + E_role[role(.)]`` (V, d), and attending over the known positions is
    the same as attending over all V tokens with the unknown ones masked out:

        k_t, v_t = T W_k + b_k, T W_v + b_v                (V, d): one projection for the whole vocab
        s        = q k_t^T / sqrt(d_head), -inf where the token is not visible      per head (B, Lq, V)
        s_x      = q k_x / sqrt(d_head)                    one extra key per query, always visible
                                                           (LINK-AE: the query pair itself;
                                                            LINK-AR: a learned start slot)
        a        = softmax([s, s_x]) [v_t; v_x]
        x        = LayerNorm(x_q + Dropout(a W_o))
        out      = LayerNorm(x + Dropout(W_2 Dropout(ReLU(W_1 x))))

    No padding, no positions: the answer depends only on the visible set, so it is invariant to the
    order of the knowns by construction. The arithmetic is identical to a padded sequence encoder's
    query row, but keys/values cost one (V, d) x (d, 2d) product per step instead of one per position
    per example, which makes CPU training and single queries several times faster.

    ``x_q`` (B, Lq, d); ``tokens`` (V, d); ``visible`` (B, Lq, V) bool; ``extra`` (B or 1, Lq or 1, d).
    """

    def __init__(self, d_model: int, n_heads: int, d_ff: int, dropout: float) -> None:
        super().__init__()
        if d_model % n_heads:
            raise ValueError(f"d_model {d_model} is not divisible by n_heads {n_heads}")
        self.n_heads = n_heads
        self.q = nn.Linear(d_model, d_model)
        self.kv = nn.Linear(d_model, 2 * d_model)
        self.o = nn.Linear(d_model, d_model)
        self.ln1 = nn.LayerNorm(d_model)
        self.ff1 = nn.Linear(d_model, d_ff)
        self.ff2 = nn.Linear(d_ff, d_model)
        self.ln2 = nn.LayerNorm(d_model)
        self.dropout = dropout
        self._kv_cache: Tensor | None = None

    def train(self, mode: bool = True) -> "Block":
        self._kv_cache = None            # weights may change (training) or be replaced (loading)
        return super().train(mode)

    def token_kv(self, tokens: Tensor) -> Tensor:
        """Keys/values of the whole vocabulary (V, 2d); cached while answering without gradients."""
        if self.training or torch.is_grad_enabled():
            return self.kv(tokens)
        if self._kv_cache is None:
            self._kv_cache = self.kv(tokens)
        return self._kv_cache

    def forward(self, x_q: Tensor, tokens: Tensor, visible: Tensor, extra: Tensor,
                return_attention: bool = False) -> tuple[Tensor, Tensor | None]:
        B, Lq, d = x_q.shape
        H, dh, V, N = self.n_heads, d // self.n_heads, tokens.shape[0], B * Lq
        # heads first, queries flattened: (H, N, dh) @ (H, dh, V) is a plain batched matmul
        q = self.q(x_q).view(N, H, dh).transpose(0, 1) * (1.0 / math.sqrt(dh))   # (H, N, dh)
        k_t, v_t = self.token_kv(tokens).view(V, 2, H, dh).permute(1, 2, 0, 3)    # 2 x (H, V, dh)
        kv_x = self.kv(extra).expand(B, Lq, 2 * d).reshape(N, 2, H, dh)
        k_x, v_x = kv_x.permute(1, 2, 0, 3)                                        # 2 x (H, N, dh)
        # -inf where a token is not visible, added (x + 0 is x: the same numbers as masked_fill, no backward op)
        bias = torch.zeros(1, N, V, dtype=q.dtype).masked_fill_(~visible.reshape(1, N, V), float("-inf"))
        s_t = q @ k_t.transpose(-1, -2) + bias                                   # (H, N, V)
        s_x = (q * k_x).sum(-1, keepdim=True)                                      # (H, N, 1)
        att = torch.softmax(torch.cat([s_t, s_x], -1), dim=-1)                     # (H, N, V+1)
        a = dropout(att, self.dropout, self.training)
        y = a[..., :V] @ v_t + a[..., V:] * v_x                                    # (H, N, dh)
        y = y.transpose(0, 1).reshape(B, Lq, d)
        return self._residual_ff(x_q, y), (att.mean(0).view(B, Lq, V + 1) if return_attention else None)

    def forward_ids(self, x_q: Tensor, tokens: Tensor, key_ids: Tensor, allowed: Tensor, extra: Tensor) -> Tensor:
        """The same layer with the keys given as value ids (B, Lk) of ``tokens`` and ``allowed``
        (B, Lq, Lk): cheaper than the vocabulary mask when many queries share few keys (LINK-AR's
        training, where every position of an observation is a query)."""
        B, Lq, d = x_q.shape
        H, dh, Lk = self.n_heads, d // self.n_heads, key_ids.shape[1]
        q = self.q(x_q).view(B, Lq, H, dh).transpose(1, 2) * (1.0 / math.sqrt(dh))   # (B, H, Lq, dh)
        kv = self.token_kv(tokens)[key_ids]                                         # (B, Lk, 2d)
        kv_x = self.kv(extra).reshape(-1, 1, 2 * d).expand(B, 1, 2 * d)             # the extra key, last
        k, v = torch.cat([kv, kv_x], 1).view(B, Lk + 1, 2, H, dh).permute(2, 0, 3, 1, 4)  # 2 x (B, H, Lk+1, dh)
        # -inf where a key is not allowed, as an additive bias (no gradient; cheaper than masked_fill)
        bias = torch.zeros(B, 1, Lq, Lk + 1, dtype=q.dtype)
        bias[..., :Lk].masked_fill_(~allowed[:, None], float("-inf"))
        att = dropout(torch.softmax(q @ k.transpose(-1, -2) + bias, dim=-1), self.dropout, self.training)
        y = att @ v                                                                 # (B, H, Lq, dh)
        return self._residual_ff(x_q, y.transpose(1, 2).reshape(B, Lq, d))

    def _residual_ff(self, x_q: Tensor, y: Tensor) -> Tensor:
        x = self.ln1(x_q + dropout(self.o(y), self.dropout, self.training))
        f = self.ff2(dropout(F.relu(self.ff1(x)), self.dropout, self.training))
        return self.ln2(x + dropout(f, self.dropout, self.training))


def known_mask(known: np.ndarray, n_values: int) -> Tensor:
    """(n, L) value ids padded with -1 -> (n, V) bool set membership."""
    return torch.from_numpy(numpy_ops.known_mask(known, n_values))


# ---- 1-N missing-one examples and their loss --------------------------------------------------------
def masked_examples(data: Dataset) -> tuple[list[np.ndarray], np.ndarray, list[list[int]], list[list[int]]]:
    """Every (observation minus one value, masked role) grouped order-free, with all true values.

    Returns the remaining values (sorted), the masked role, the true values of each group and how
    often each was seen, in first-seen order (deterministic). The grouping key is the order-free
    input, not the mask position (the LINK public code's pitfall: it splits identical inputs of
    multi-valued roles). The counts matter: where a context repeats (small vocabularies, noisy
    labels), the set of values seen with it is not its distribution.
    """
    role = data.schema.value_role
    groups: dict[tuple[tuple[int, ...], int], dict[int, int]] = {}
    for row in data.rows:
        values = row.tolist()
        for j, v in enumerate(values):
            key = (tuple(values[:j] + values[j + 1:]), int(role[v]))
            hits = groups.setdefault(key, {})
            hits[v] = hits.get(v, 0) + 1
    known = [np.array(k, dtype=np.int64) for k, _ in groups]
    target = np.array([r for _, r in groups], dtype=np.int64)
    return known, target, [list(h) for h in groups.values()], [list(h.values()) for h in groups.values()]


def example_targets(truth: list[list[int]], counts: list[list[int]], n_values: int) -> Tensor:
    """(N, V) float rows of the counts of each group's true values (``masked_examples``)."""
    y = torch.zeros(len(truth), n_values)
    for i, (vs, cs) in enumerate(zip(truth, counts)):
        y[i, vs] = torch.tensor(cs, dtype=torch.float32)
    return y


def masked_tensors(data: Dataset) -> tuple[Tensor, Tensor, Tensor]:
    """The 1-N training examples of ``masked_examples`` as tensors: the known set (N, V) bool, the
    masked role (N,) and the counts of each example's true values (N, V) (LINK-AE and logreg)."""
    V = data.schema.n_values
    known_l, target, truth, counts = masked_examples(data)
    return known_mask(pad_rows(known_l, -1), V), torch.from_numpy(target), example_targets(truth, counts, V)


def index_batches(n: int, batch_size: int) -> Callable[[np.random.Generator], Iterator[Tensor]]:
    """One epoch of shuffled index minibatches over ``n`` examples, as tensors, for ``training.train``."""
    def batches(rng: np.random.Generator) -> Iterator[Tensor]:
        for idx in minibatches(n, batch_size, rng):
            yield torch.from_numpy(idx)
    return batches


def candidate_softmax_loss(logits: Tensor, cand: Tensor, counts: Tensor, label_smoothing: float) -> Tensor:
    """Cross-entropy of ``softmax(logits)`` over the candidates ``cand`` (B, V) against each row's
    empirical distribution ``counts / counts.sum()``, with ``label_smoothing`` spread uniformly over
    the candidates; rows weigh by their count (the same as one row per original example)."""
    y = counts * cand
    n = y.sum(1, keepdim=True)
    if label_smoothing:
        y = (1.0 - label_smoothing) * y / n.clamp(min=1e-9) + label_smoothing * cand / cand.sum(1, keepdim=True).clamp(min=1)
    else:                                                # the same numbers with fewer passes
        y = y / n.clamp(min=1e-9)
    off = ~cand
    logp = torch.log_softmax(logits.masked_fill(off, float("-inf")), dim=1)
    ce = -(y * logp.masked_fill(off, 0.0)).sum(1)
    w = n[:, 0]
    return (ce * w).sum() / w.sum().clamp(min=1e-9)


# ---- evaluation during training ------------------------------------------------------------------
@dataclass
class MissingOneEval:
    """Missing-one queries of a dataset with their true values and candidate masks, computed once."""

    queries: QueryBatch
    true: np.ndarray
    mask: np.ndarray

    def mrr(self, scores: np.ndarray) -> float:
        """Unfiltered MRR of (n, V) scores (higher is better; any monotone score works)."""
        return summarise(realistic_rank(scores, self.true, self.mask))["mrr"]

    def nll(self, logits: np.ndarray) -> float:
        """Mean -log softmax(logits)[true] over each query's candidates."""
        logp = numpy_ops.candidate_log_softmax(logits.astype(np.float64), self.mask)
        return float(-np.mean(logp[np.arange(len(self.true)), self.true])) if len(self.true) else 0.0

    def score(self, logits: np.ndarray, nll_weight: float = 0.01) -> float:
        """What training maximises on validation: MRR, with the NLL as a tie-breaker (an NLL lower
        by 0.1 is worth 0.001 MRR). MRR alone is flat once the ranking settles, so early stopping
        kept weights that ranked well but were still far from the probabilities."""
        return self.mrr(logits) - nll_weight * self.nll(logits)


def missing_one_eval(schema: Schema, data: Dataset) -> MissingOneEval:
    queries, true, _ = missing_one(data)
    return MissingOneEval(queries, true, candidate_mask(schema, queries))


# ---- persistence -------------------------------------------------------------------------------
def module_state(model: nn.Module) -> dict[str, np.ndarray]:
    """Parameters and buffers as float32/int numpy arrays (safetensors-ready)."""
    return {k: v.detach().cpu().numpy().copy() for k, v in model.state_dict().items()}


def load_module_state(model: nn.Module, tensors: dict[str, np.ndarray]) -> None:
    """Load numpy arrays into ``model``; raises KeyError / ValueError when they do not fit."""
    own = model.state_dict()
    missing = sorted(set(own) - set(tensors))
    extra = sorted(set(tensors) - set(own))
    if missing or extra:
        raise KeyError(f"weights do not match the model: missing {missing}, unexpected {extra}")
    tensors = {k: (np.asarray(t).reshape(()) if own[k].dim() == 0 and np.size(t) == 1 else t)   # safetensors
               for k, t in tensors.items() if k in own}                                          # saves 0-d as 1-d
    for k, v in own.items():
        if tuple(tensors[k].shape) != tuple(v.shape):
            raise ValueError(f"weight {k!r} has shape {tuple(tensors[k].shape)}, the model needs {tuple(v.shape)}")
    model.load_state_dict({k: torch.from_numpy(np.array(tensors[k])) for k in own})
    model.eval()
