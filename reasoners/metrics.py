"""Ranking metrics shared by training (validation MRR) and the evaluation harness.

Ties use the realistic rank: the mean of the optimistic and the pessimistic rank (PyKEEN's
recommendation), so a reasoner that gives every candidate the same score gets the expected rank of a
random order, not rank 1.
"""

from __future__ import annotations

import numpy as np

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
