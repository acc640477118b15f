"""A reasoner's answers -> scores: realistic ranks, NLL and top-1 calibration, per role and per k;
object search by the product of marginals and by the chain-rule joint."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from linkkb.ontology import QueryBatch, ReasonerError, Schema

from ..base import Reasoner
from ..chain import chain_joint
from ..contract import checked_predictor
from ..metrics import candidate_mask, ece, nll, realistic_rank, summarise_probs, top1, true_probability
from .protocol import KS
from .queries import RankQueries, SearchQueries
from .results import TaskScore

def predict_checked(model: Reasoner, batch: QueryBatch, batch_size: int = 8192) -> np.ndarray:
    """``model.predict`` in chunks, checked against the ``predict`` contract (shape, finite,
    non-negative, zero outside the candidates, rows summing to one), or ``ReasonerFailure``."""
    return checked_predictor(model, model.schema, batch_size)(batch)


def score_ranking(task: str, q: RankQueries, probs: np.ndarray, schema: Schema, seconds: float) -> TaskScore:
    """Realistic ranks of the true values (among the filtered candidates), the probability of each
    true value (NLL) and the top-1 confidence and correctness (ECE), unfiltered: the reasoner's own
    distribution over the target role. Overall, per role, per k."""
    ranks = realistic_rank(probs, q.true, q.candidates)
    p_true = true_probability(probs, q.true)
    conf, correct = top1(probs, q.true, candidate_mask(schema, q.batch))

    def summary(sel: np.ndarray) -> dict[str, float]:
        return summarise_probs(ranks[sel], p_true[sel], conf[sel], correct[sel])

    role = q.batch.target
    names = np.array(schema.role_names, dtype=object)
    per_role = {schema.role_names[r]: summary(role == r) for r in np.unique(role)}
    per_k: dict[int, dict[str, float]] = {}
    if "k" in q.extra:
        ks = np.asarray(q.extra["k"], dtype=np.int64)
        per_k = {int(k): summary(ks == k) for k in (q.ks or np.unique(ks).tolist())}
    columns = {"qid": q.qid.tolist(), "target_role": names[role].tolist(),
               "true_value": [schema.value_name(int(v))[1] for v in q.true],
               "n_candidates": q.candidates.sum(1).tolist(), "rank": ranks.tolist(), "p_true": p_true.tolist()}
    columns.update(q.extra)
    return TaskScore(task, seconds, summary(np.ones(len(ranks), dtype=bool)), per_role, per_k, {}, columns)


def _search_ranks(scores: np.ndarray, q: SearchQueries) -> tuple[np.ndarray, np.ndarray]:
    """Realistic rank of the own pair among all pairs, and of the best-scored acceptable pair among
    the non-acceptable ones (the position of the first acceptable answer)."""
    everything = np.ones_like(q.acceptable)
    own = realistic_rank(scores, q.own, everything)
    best = np.argmax(np.where(q.acceptable, scores, -np.inf), axis=1)
    anyr = realistic_rank(scores, best, ~q.acceptable)
    return own, anyr


def _search_metrics(own: np.ndarray, anyr: np.ndarray, p_own: np.ndarray, conf: np.ndarray,
                    correct: np.ndarray) -> dict[str, float]:
    out = {"mrr": float(np.mean(1.0 / own)) if len(own) else float("nan"), "n": int(len(own)),
           "nll": nll(p_own), "ece": ece(conf, correct)}
    for k in KS:
        out[f"hits@{k}"] = float(np.mean(own <= k)) if len(own) else float("nan")
        out[f"hits_any@{k}"] = float(np.mean(anyr <= k)) if len(anyr) else float("nan")
    return out


def score_search(model: Reasoner, q: SearchQueries, batch_size: int) -> TaskScore:
    """Product of marginals for every reasoner; the chain-rule joint too when ``exact_joint``."""
    schema = model.schema
    rs, ls = schema.role_slice(q.outer_role), schema.role_slice(q.inner_role)
    n, R, L = len(q), rs.stop - rs.start, ls.stop - ls.start
    t0 = time.perf_counter()
    p_outer = predict_checked(model, q.batch, batch_size)[:, rs]
    p_inner = predict_checked(model, QueryBatch(q.batch.known, np.full(n, q.inner_role)), batch_size)[:, ls]
    modes = {"product": (p_outer[:, :, None] * p_inner[:, None, :]).reshape(n, R * L)}
    if model.exact_joint and n:
        # p(outer | k) p(inner | outer, k) by the one chain-rule implementation (linkkb.reasoners.chain)
        joints = chain_joint(lambda b: predict_checked(model, b, batch_size), schema, q.batch.known_lists(),
                             [[q.outer_role, q.inner_role]] * n)
        joint = np.zeros((n, R * L))
        for i, (vals, probs) in enumerate(joints):
            joint[i, (vals[:, 0] - rs.start) * L + (vals[:, 1] - ls.start)] = probs
        modes["joint"] = joint
    seconds = time.perf_counter() - t0
    search, columns = {}, {"qid": q.qid.tolist(), "instance_id": q.instance_id,
                           "n_acceptable": q.acceptable.sum(1).tolist()}
    for mode, scores in modes.items():
        own, anyr = _search_ranks(scores, q)
        pairs = scores / np.maximum(scores.sum(1, keepdims=True), 1e-300)       # a distribution over pairs
        p_own = pairs[np.arange(n), q.own]
        best = np.argmax(pairs, axis=1)
        search[mode] = _search_metrics(own, anyr, p_own, pairs[np.arange(n), best], best == q.own)
        columns[f"rank_own_{mode}"] = own.tolist()
        columns[f"rank_any_{mode}"] = anyr.tolist()
        columns[f"p_own_{mode}"] = p_own.tolist()
    return TaskScore("object-search", seconds, {}, {}, {}, search, columns)


def attention_matrix(model: Any, q: RankQueries, schema: Schema, batch_size: int = 8192) -> dict[str, Any]:
    """Mean attention of the query position over known roles, per target role (paper Fig. 5).

    ``model.attention(batch)`` gives (n, L) weights over ``batch.known`` positions; the weights of a
    query's known positions of one role are summed, then averaged over the queries of each target role.
    """
    att = np.concatenate([np.asarray(model.attention(q.batch.slice(s, s + batch_size)), dtype=np.float64)
                          for s in range(0, len(q), batch_size)])
    known = q.batch.known
    if att.shape != known.shape:
        raise ReasonerError(f"attention returned shape {att.shape}, expected {known.shape}")
    R = schema.n_roles
    total = np.zeros((R, R))
    rows, cols = np.nonzero(known >= 0)
    np.add.at(total, (q.batch.target[rows], schema.value_role[known[rows, cols]]), att[rows, cols])
    count = np.bincount(q.batch.target, minlength=R).astype(np.float64)
    present = np.flatnonzero(count > 0)
    matrix = total[present] / count[present, None]
    return {"target_roles": [schema.role_names[r] for r in present], "known_roles": list(schema.role_names),
            "matrix": matrix.tolist()}


