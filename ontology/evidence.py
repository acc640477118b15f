"""Soft evidence: two kinds, because a robot has two kinds of uncertain input.

- :func:`belief` (Jeffrey's rule): the weights ARE the robot's probability for the role's value,
  already fused with everything it knows (``{"material": belief({"glass": 0.7, "plastic": 0.3})}``).
  The answer is the mixture of the answers for each value, weighted by the belief:
  ``P(t | k) = sum_v q(v) P(t | v, k)``. The belief is not revised by the other knowns.
  A plain dict of value -> probability in a query means a belief (the historic behaviour).
- :func:`likelihood` (virtual evidence, Pearl): the weights are a sensor's likelihood
  ``L(v) ~ P(reading | value = v)``, only their ratios matter. Each value is weighted by
  ``L(v) * P(v | other knowns)`` and the weights are normalised, then mixed as above; so a detector
  that is unsure between cup and bowl is resolved by the context (in the sink, wet, ...).
  Detector scores, material classifier outputs and color distances are likelihood-like
  (see ``linkkb.adapters.perception``); a zero likelihood rules a value out exactly, which is how the
  language adapter says "not dirty" or "a dish" (a category of classes).

Weights must be finite numbers >= 0 with a positive sum; anything else is refused with
:class:`QueryError` naming the role and the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, Mapping

from .errors import QueryError

BELIEF = "belief"
LIKELIHOOD = "likelihood"
KINDS = (BELIEF, LIKELIHOOD)


@dataclass(frozen=True)
class SoftEvidence:
    """Weights over some values of one role, and how to read them (``kind``: belief or likelihood).

    Iterating yields ``(value, weight)`` pairs. A belief is normalised to sum to one; a likelihood
    keeps its given scale (only ratios matter)."""

    kind: str
    weights: tuple[tuple[str, float], ...]

    def __iter__(self) -> Iterator[tuple[str, float]]:
        return iter(self.weights)

    def __len__(self) -> int:
        return len(self.weights)

    def as_dict(self) -> dict[str, float]:
        return dict(self.weights)


def check_weights(weights: Mapping[str, object], role: str = "", kind: str = BELIEF) -> dict[str, float]:
    """Validated float weights, or :class:`QueryError`: not a mapping, empty, a weight that is not a
    number, NaN or infinite, negative, or all weights zero."""
    where = f"soft evidence ({kind}) for {role!r}" if role else f"soft evidence ({kind})"
    if kind not in KINDS:
        raise QueryError(f"unknown kind of soft evidence {kind!r}; use {' or '.join(KINDS)}")
    if not isinstance(weights, Mapping):
        raise QueryError(f"{where} must map values to weights, not {type(weights).__name__}")
    if not weights:
        raise QueryError(f"{where} has no values")
    out: dict[str, float] = {}
    for value, w in weights.items():
        if isinstance(w, bool) or not isinstance(w, (int, float)) and not hasattr(w, "__float__"):
            raise QueryError(f"{where}: the weight of {value!r} is {w!r}, not a number")
        x = float(w)  # type: ignore[arg-type]
        if math.isnan(x) or math.isinf(x):
            raise QueryError(f"{where}: the weight of {value!r} is {x}; weights must be finite")
        if x < 0:
            raise QueryError(f"{where}: the weight of {value!r} is negative ({x}); weights must be >= 0")
        out[str(value)] = out.get(str(value), 0.0) + x
    if sum(out.values()) <= 0:
        raise QueryError(f"{where}: every weight is zero, so no value is possible")
    return out


def belief(weights: Mapping[str, float], role: str = "") -> SoftEvidence:
    """Jeffrey soft evidence: the robot's own probability over the role's values (normalised)."""
    w = check_weights(weights, role, BELIEF)
    total = sum(w.values())
    return SoftEvidence(BELIEF, tuple((v, x / total) for v, x in w.items()))


def likelihood(weights: Mapping[str, float], role: str = "") -> SoftEvidence:
    """Virtual evidence: a sensor's likelihood of its reading under each value (scale-free).
    Values not listed have likelihood zero (they are ruled out)."""
    return SoftEvidence(LIKELIHOOD, tuple(check_weights(weights, role, LIKELIHOOD).items()))


def as_soft(value: object, role: str = "") -> SoftEvidence:
    """A SoftEvidence as given, or a plain mapping read as a belief (Jeffrey)."""
    if isinstance(value, SoftEvidence):
        if value.kind == BELIEF:
            return belief(dict(value.weights), role)
        return likelihood(dict(value.weights), role)
    return belief(value, role)  # type: ignore[arg-type]
