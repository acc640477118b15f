"""The chain rule: a joint answer over several target roles from any reasoner's single-role answers.

    p(a, b, c | k) = p(a | k) * p(b | a, k) * p(c | a, b, k)

One batched ``predict`` call per target (chain step). A branch whose probability is zero is dropped
as soon as it appears, so the number of queries grows only with the values that are possible. For
reasoners that declare ``exact_joint`` (an autoregressive model, the Bayes posterior) this is the
model's own joint; for the others it is a pseudo-joint that depends on the order of the targets.

This is the ONE implementation of the chain rule in linkkb: the knowledge base (joint queries,
virtual evidence) and the evaluation harness (object search) both call :func:`chain_joint`.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from linkkb.ontology import QueryBatch, Schema

from .contract import checked_predictor

Predict = Callable[[QueryBatch], np.ndarray]


def checked_predict(model, schema: Schema, batch_size: int = 8192) -> Predict:
    """``model.predict`` in chunks, every answer checked against the ``predict`` contract
    (:func:`linkkb.reasoners.contract.checked_predictor`): a broken answer is a ``ReasonerFailure``."""
    return checked_predictor(model, schema, batch_size)


def chain_joint(predict: Predict, schema: Schema, known: Sequence[Sequence[int]],
                targets: Sequence[Sequence[int]], weights: Sequence[float] | None = None
                ) -> list[tuple[np.ndarray, np.ndarray]]:
    """The chain-rule joint over each query's target roles.

    ``known[i]``: value ids known in query i; ``targets[i]``: its target role ids, in chain order
    (all queries may have different chains); ``weights[i]`` multiplies query i's joint (default 1).
    ``predict`` answers a :class:`QueryBatch` with ``(n, n_values)`` probabilities (see
    :func:`checked_predict`).

    Returns, per query, ``(values, probs)``: ``values`` an ``(m, T)`` array of value ids (one row per
    combination with positive probability, columns in target order) and ``probs`` its ``(m,)``
    probabilities. A value already known in a multi-valued target role is not a candidate.
    """
    n = len(known)
    if len(targets) != n:
        raise ValueError("known and targets need one entry per query")
    w0 = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64)
    chains = [list(map(int, t)) for t in targets]
    slices = [schema.role_slice(r) for r in range(schema.n_roles)]
    out_vals: list[list[np.ndarray]] = [[] for _ in range(n)]
    out_probs: list[list[np.ndarray]] = [[] for _ in range(n)]
    # chain states: owner query, weight so far, known ids, chosen values so far
    owner = [i for i in range(n) if chains[i]]
    weight = [float(w0[i]) for i in owner]
    knowns = [sorted(map(int, known[i])) for i in owner]
    chosen: list[tuple[int, ...]] = [() for _ in owner]
    while owner:
        step_roles = [chains[q][len(c)] for q, c in zip(owner, chosen)]
        probs = predict(QueryBatch.from_lists(knowns, step_roles))
        new_owner, new_weight, new_known, new_chosen = [], [], [], []
        for row, q, w, ids, c, role in zip(probs, owner, weight, knowns, chosen, step_roles):
            sl = slices[role]
            cand = np.arange(sl.start, sl.stop)
            p = w * row[sl]
            keep = (p > 0) & ~np.isin(cand, ids)
            cand, p = cand[keep], p[keep]
            if len(c) + 1 == len(chains[q]):
                if len(cand):
                    vals = np.empty((len(cand), len(c) + 1), dtype=np.int64)
                    vals[:, :len(c)] = c
                    vals[:, -1] = cand
                    out_vals[q].append(vals)
                    out_probs[q].append(p)
                continue
            for g, pg in zip(cand.tolist(), p.tolist()):
                new_owner.append(q)
                new_weight.append(pg)
                new_known.append(sorted(ids + [g]))
                new_chosen.append(c + (g,))
        owner, weight, knowns, chosen = new_owner, new_weight, new_known, new_chosen
    result = []
    for q in range(n):
        T = len(chains[q])
        if out_vals[q]:
            result.append((np.concatenate(out_vals[q]), np.concatenate(out_probs[q])))
        else:
            result.append((np.zeros((0, T), dtype=np.int64), np.zeros(0)))
    return result
