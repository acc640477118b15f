"""Ranking metrics shared by training (validation MRR) and the evaluation harness.

Ties use the realistic rank: the mean of the optimistic and the pessimistic rank (PyKEEN's
recommendation), so a reasoner that gives every candidate the same score gets the expected rank of a
random order, not rank 1.
"""

from __future__ import annotations

import numpy as np

from typing import Sequence

from linkkb.ontology import Dataset, QueryBatch, Schema


def candidate_mask(schema: Schema, batch: QueryBatch) -> np.ndarray:
    """(n, V) bool: the values of each query's target role that are not already known."""
    mask = schema.value_role[None, :] == batch.target[:, None]
    rows, cols = np.nonzero(batch.known >= 0)
    mask[rows, batch.known[rows, cols]] = False
    return mask


def realistic_rank(scores: np.ndarray, true: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Realistic rank of ``true[i]`` among the ``candidates[i]`` by ``scores[i]`` (higher is better).

    The true value is always ranked, even if a caller's mask left it out.
    """
    n = len(true)
    s_true = scores[np.arange(n), true][:, None]
    cand = candidates.copy()
    cand[np.arange(n), true] = False
    better = ((scores > s_true) & cand).sum(1)
    tied = ((scores == s_true) & cand).sum(1)
    return 1.0 + better + tied / 2.0


def summarise(ranks: np.ndarray) -> dict[str, float]:
    """MRR and Hits@1/2/3 of realistic ranks (micro-average)."""
    ranks = np.asarray(ranks, dtype=np.float64)
    if len(ranks) == 0:
        return {"mrr": float("nan"), "hits@1": float("nan"), "hits@2": float("nan"), "hits@3": float("nan"), "n": 0}
    return {"mrr": float(np.mean(1.0 / ranks)), "hits@1": float(np.mean(ranks <= 1)),
            "hits@2": float(np.mean(ranks <= 2)), "hits@3": float(np.mean(ranks <= 3)), "n": int(len(ranks))}


def missing_one(dataset: Dataset) -> tuple[QueryBatch, np.ndarray, np.ndarray]:
    """Every pair of every observation hidden in turn: (queries, true value ids, row index)."""
    known, target, true, row = [], [], [], []
    role = dataset.schema.value_role
    for i, values in enumerate(dataset.rows):
        for j, v in enumerate(values):
            known.append(np.delete(values, j))
            target.append(role[v])
            true.append(v)
            row.append(i)
    return QueryBatch.from_lists(known, target), np.asarray(true, dtype=np.int64), np.asarray(row, dtype=np.int64)


def completions(*datasets: Dataset) -> dict[frozenset, set[int]]:
    """Masked input (an observation minus one value) -> every value that completes it into an
    observation of the given datasets. Used for the filtered setting."""
    table: dict[frozenset, set[int]] = {}
    for ds in datasets:
        for values in ds.rows:
            full = frozenset(values.tolist())
            for v in full:
                table.setdefault(full - {v}, set()).add(v)
    return table


def filtered_mask(batch: QueryBatch, true: np.ndarray, candidates: np.ndarray,
                  table: dict[frozenset, set[int]]) -> np.ndarray:
    """Remove from ``candidates`` every value other than the true one that completes the query's
    knowns into an existing observation (the paper's filtered setting)."""
    cand = candidates.copy()
    for i, k in enumerate(batch.known_lists()):
        for v in table.get(frozenset(k.tolist()), ()):
            if v != true[i]:
                cand[i, v] = False
    return cand


def quick_mrr(probs: np.ndarray, schema: Schema, batch: QueryBatch, true: np.ndarray) -> float:
    """Unfiltered missing-one MRR, cheap enough to run every epoch for early stopping."""
    return summarise(realistic_rank(probs, true, candidate_mask(schema, batch)))["mrr"]


# ---- vectorised helpers for the evaluation harness (known-k, object search, query files) ----------

def multi_hot(rows: "list[np.ndarray] | np.ndarray", n_values: int) -> np.ndarray:
    """(n, n_values) float32 indicator of value-id lists or of a PAD-padded (n, L) array."""
    out = np.zeros((len(rows), n_values), dtype=np.float32)
    if isinstance(rows, np.ndarray) and rows.ndim == 2:
        r, c = np.nonzero(rows >= 0)
        out[r, rows[r, c]] = 1.0
        return out
    for i, row in enumerate(rows):
        out[i, np.asarray(row, dtype=np.int64)] = 1.0
    return out


def _value_bitsets(M: np.ndarray) -> np.ndarray:
    """(V + 1, W) uint64: row v is the bitset of the observations (rows of the multi-hot ``M``) that
    hold value v; the last row, used for padding, holds every observation."""
    N, V = M.shape
    bits = np.packbits(np.concatenate([M.T > 0, np.ones((1, N), dtype=bool)]), axis=1, bitorder="little")
    pad = (-bits.shape[1]) % 8
    return np.ascontiguousarray(np.pad(bits, ((0, 0), (0, pad)))).view(np.uint64)


def _containing(known: np.ndarray, bitsets: np.ndarray, chunk: int = 4096):
    """Yield (start, (c, W) uint64): the bitset of the observations holding every known value of
    queries start..start+c (``known`` is a PAD-padded (n, L) array of value ids)."""
    pad_row = len(bitsets) - 1
    for s in range(0, len(known), chunk):
        k = known[s:s + chunk]
        yield s, np.bitwise_and.reduce(bitsets[np.where(k >= 0, k, pad_row)], axis=1)


def observation_matrix(datasets: "Sequence[Dataset]", n_values: int) -> np.ndarray:
    """(N, n_values) float32 multi-hot of every observation of the datasets (for the helpers below)."""
    return multi_hot([r for ds in datasets for r in ds.rows], n_values)


def contained_in_any(batch: QueryBatch, observations: "Sequence[Dataset] | np.ndarray", n_values: int) -> np.ndarray:
    """(n,) bool: the query's known values are a subset of some observation (datasets or an
    ``observation_matrix``): the known-k novelty test, such a query asks a relation already seen."""
    M = observations if isinstance(observations, np.ndarray) else observation_matrix(observations, n_values)
    out = np.zeros(len(batch), dtype=bool)
    if not len(M) or not len(batch):
        return out
    for s, rows in _containing(batch.known, _value_bitsets(M)):
        out[s:s + len(rows)] = rows.any(1)
    return out


def cooccurring_values(batch: QueryBatch, observations: "Sequence[Dataset] | np.ndarray", n_values: int) -> np.ndarray:
    """(n, n_values) bool: value v co-occurs with all of the query's knowns in some observation
    (known + {v} is a subset of one). The known values themselves are included."""
    M = observations if isinstance(observations, np.ndarray) else observation_matrix(observations, n_values)
    out = np.zeros((len(batch), n_values), dtype=bool)
    if not len(M) or not len(batch):
        return out
    bits = _value_bitsets(M)
    for s, rows in _containing(batch.known, bits, chunk=256):
        out[s:s + len(rows)] = (rows[:, None, :] & bits[None, :-1, :]).any(2)
    return out


def filtered_mask_fast(batch: QueryBatch, true: np.ndarray, candidates: np.ndarray,
                       datasets: "Sequence[Dataset]") -> np.ndarray:
    """``filtered_mask(batch, true, candidates, completions(*datasets))`` without Python loops.

    Each value gets a random 64-bit code and a set the wrapping sum of its codes; an observation
    minus one value v is a key, and a query's knowns are looked up among the keys by sorting. Every
    match is then checked exactly (same value set), so a hash collision can never remove a candidate.
    """
    cand = candidates.copy()
    rows = [r for ds in datasets for r in ds.rows]
    if not rows or not len(batch):
        return cand
    n_values = candidates.shape[1]
    codes = np.random.default_rng(0x11CC).integers(0, 2**63, n_values, dtype=np.uint64) * np.uint64(2) + np.uint64(1)
    lens = np.array([len(r) for r in rows])
    flat = np.concatenate(rows).astype(np.int64)
    owner = np.repeat(np.arange(len(rows)), lens)
    with np.errstate(over="ignore"):
        sums = np.add.reduceat(codes[flat], np.r_[0, np.cumsum(lens)[:-1]]) if len(flat) else np.zeros(0, np.uint64)
        sums[lens == 0] = 0
        keys = sums[owner] - codes[flat]                         # observation minus one value
        valid = batch.known >= 0
        qkeys = np.where(valid, codes[np.where(valid, batch.known, 0)], np.uint64(0)).sum(1, dtype=np.uint64)
    order = np.argsort(keys, kind="stable")
    keys, flat, owner = keys[order], flat[order], owner[order]
    lo, hi = np.searchsorted(keys, qkeys, "left"), np.searchsorted(keys, qkeys, "right")
    q = np.repeat(np.arange(len(batch)), hi - lo)
    if not len(q):
        return cand
    counts = hi - lo
    e = np.repeat(lo, counts) + np.arange(len(q)) - np.repeat(np.cumsum(counts) - counts, counts)
    v = flat[e]
    # exact check of each match: the observation minus v holds exactly the query's knowns
    obs_mh = multi_hot(rows, n_values).astype(bool)
    masked = obs_mh[owner[e]]
    masked[np.arange(len(e)), v] = False
    known_mh = multi_hot(batch.known, n_values).astype(bool)
    same = (masked == known_mh[q]).all(1) & (v != true[q])
    cand[q[same], v[same]] = False
    return cand


# ---- probabilities: NLL and calibration ---------------------------------------------------------------

NLL_FLOOR = 1e-12           # a probability of 0 for the true value counts as -log(1e-12) = 27.6 nats
ECE_BINS = 10


def true_probability(probs: np.ndarray, true: np.ndarray) -> np.ndarray:
    """(n,) the probability each query's answer gives its true value (unfiltered: the reasoner's own
    distribution over the target role's candidates)."""
    return probs[np.arange(len(true)), true].astype(np.float64)


def top1(probs: np.ndarray, true: np.ndarray, candidates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(confidence, correct): the largest candidate probability and whether its value is the true one."""
    p = np.where(candidates, probs, -np.inf)
    best = np.argmax(p, axis=1)
    conf = probs[np.arange(len(true)), best].astype(np.float64)
    return conf, best == true


def nll(p_true: np.ndarray) -> float:
    """Mean negative log-likelihood (nats) of the true values, floored at ``NLL_FLOOR``."""
    p_true = np.asarray(p_true, dtype=np.float64)
    return float(np.mean(-np.log(np.maximum(p_true, NLL_FLOOR)))) if len(p_true) else float("nan")


def ece(confidence: np.ndarray, correct: np.ndarray, bins: int = ECE_BINS) -> float:
    """Expected calibration error of the top-1 answers: queries binned by confidence into ``bins``
    equal-width bins; sum over bins of (share of queries) x |accuracy - mean confidence|."""
    confidence = np.asarray(confidence, dtype=np.float64)
    correct = np.asarray(correct, dtype=np.float64)
    if not len(confidence):
        return float("nan")
    which = np.minimum((confidence * bins).astype(np.int64), bins - 1)
    total = 0.0
    for b in np.unique(which):
        sel = which == b
        total += sel.mean() * abs(correct[sel].mean() - confidence[sel].mean())
    return float(total)


def summarise_probs(ranks: np.ndarray, p_true: np.ndarray, confidence: np.ndarray, correct: np.ndarray
                    ) -> dict[str, float]:
    """``summarise(ranks)`` plus ``nll`` and ``ece`` of the same queries."""
    return {**summarise(ranks), "nll": nll(p_true), "ece": ece(confidence, correct)}
