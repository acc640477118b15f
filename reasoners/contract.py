"""The ``predict`` contract, checked at every boundary an answer crosses.

Every answer that leaves a reasoner — the KB's ask, joint ask and infer (through the chain rule),
the service (which answers through the KB), ``evaluate``, and the validation MRR of ``train`` — goes
through :func:`checked_predictor` (or :func:`check_answer`). An answer that breaks the contract of
:mod:`linkkb.reasoners.base` is refused with a :class:`ReasonerFailure` naming the reasoner and what
was wrong, so a broken plugin can never print ``1.000`` for every value, be stored, or score NLL 0.

The contract, per query row: shape ``(n, n_values)``, finite, non-negative, zero outside the query's
candidates, summing to one over them within :data:`ATOL`.
"""

from __future__ import annotations

from typing import Any, Callable, TypeVar

import numpy as np

from linkkb.ontology import QueryBatch, ReasonerError, Schema

#: How far a row's sum may stray from one (float32 networks normalise to about 1e-6).
ATOL = 1e-5

T = TypeVar("T")
Predict = Callable[[QueryBatch], np.ndarray]


class ReasonerFailure(ReasonerError):
    """A reasoner's ``fit`` or ``predict`` raised, or its answer broke the ``predict`` contract.

    ``reasoner`` is the reasoner's name, ``stage`` what it was doing ("fit", "predict"), ``error``
    the original exception (or a description of the broken contract); ``__cause__`` is set too.
    """

    def __init__(self, reasoner: str, stage: str, error: "BaseException | str") -> None:
        self.reasoner, self.stage, self.error = reasoner, stage, error
        text = error if isinstance(error, str) else f"{type(error).__name__}: {error}"
        super().__init__(f"reasoner {reasoner!r} failed in {stage}: {text}")


def reasoner_name(model: Any) -> str:
    """What a failure calls ``model``: its registered name, else its class name."""
    return getattr(model, "name", "") or type(model).__name__


def guarded(name: str, fn: Callable[..., T], *args: Any, stage: str | None = None, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)``, with any ``Exception`` turned into a :class:`ReasonerFailure` naming
    reasoner ``name`` and ``stage`` (default: the function's name). KeyboardInterrupt passes."""
    try:
        return fn(*args, **kwargs)
    except ReasonerFailure:
        raise
    except Exception as e:
        raise ReasonerFailure(name, stage or getattr(fn, "__name__", "call"), e) from e


def contract_violation(probs: np.ndarray, queries: QueryBatch, schema: Schema, atol: float = ATOL) -> str | None:
    """What is wrong with ``probs`` as the answer to ``queries`` (None: nothing)."""
    from .metrics import candidate_mask

    want = (len(queries), schema.n_values)
    if probs.shape != want:
        return f"returned shape {probs.shape}, expected {want}"
    if not len(probs):
        return None
    finite = np.isfinite(probs)
    if not finite.all():
        row = int(np.flatnonzero(~finite.all(1))[0])
        return f"returned NaN or infinite probabilities (query {row})"
    if (probs < 0).any():
        row = int(np.flatnonzero((probs < 0).any(1))[0])
        return f"returned negative probabilities (query {row}: {probs[row].min():.6g})"
    outside = np.abs(np.where(candidate_mask(schema, queries), 0.0, probs)).max(1)
    if (outside > atol).any():
        row = int(np.flatnonzero(outside > atol)[0])
        return f"put probability on values that are not candidates of the query (query {row}: {outside[row]:.6g})"
    sums = probs.sum(1)
    bad = np.flatnonzero(np.abs(sums - 1.0) > atol)
    if len(bad):
        return (f"returned rows that do not sum to one over the candidates ({len(bad)} of {len(sums)}; "
                f"query {int(bad[0])} sums to {sums[bad[0]]:.6g})")
    return None


def check_answer(name: str, probs: Any, queries: QueryBatch, schema: Schema, atol: float = ATOL) -> np.ndarray:
    """``probs`` as a float64 array if it keeps the contract for ``queries``, else
    :class:`ReasonerFailure` naming reasoner ``name``."""
    try:
        p = np.asarray(probs, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ReasonerFailure(name, "predict", f"returned {type(probs).__name__}, not an array of "
                              f"probabilities ({e})") from None
    why = contract_violation(p, queries, schema, atol)
    if why is not None:
        raise ReasonerFailure(name, "predict", why)
    return p


def checked_predictor(model: Any, schema: Schema | None = None, batch_size: int = 8192) -> Predict:
    """``model.predict`` in chunks of ``batch_size``, every chunk checked by :func:`check_answer`;
    an exception inside ``predict`` becomes a :class:`ReasonerFailure` too."""
    schema = schema if schema is not None else model.schema
    name = reasoner_name(model)

    def predict(batch: QueryBatch) -> np.ndarray:
        parts = []
        for s in range(0, len(batch), batch_size):
            part = batch.slice(s, s + batch_size)
            parts.append(check_answer(name, guarded(name, model.predict, part, stage="predict"), part, schema))
        return np.concatenate(parts) if parts else np.zeros((0, schema.n_values))

    return predict


def probe_queries(schema: Schema) -> QueryBatch:
    """Queries that touch every learned part of a model cheaply: each role with nothing known, and
    each value known alone, asked about the next role. A stored model is asked these at load."""
    R = schema.n_roles
    known: list[list[int]] = [[] for _ in range(R)]
    targets = list(range(R))
    if R > 1:
        for v in range(schema.n_values):
            known.append([v])
            targets.append((int(schema.value_role[v]) + 1) % R)
    return QueryBatch.from_lists(known, targets)
