"""A material classifier's probabilities over its own labels -> material evidence (virtual).

The classifier's labels are grounded through the schema's names and synonyms (``steel`` -> metal,
``wooden`` -> wood) or an explicit ``mapping``; labels that name no material are reported, never
guessed. The output is a likelihood: the classifier's posterior divided by its training prior when
``prior`` is given (a posterior with a flat prior is already proportional to the likelihood), so the
KB can weigh it against what the class and the scene say.
"""

from __future__ import annotations

import math
from typing import Mapping

from linkkb.ontology import LinkKBError, Schema, load_schema
from linkkb.ontology.evidence import likelihood

from .evidence import PerceptionError, Reading

SUM_TOLERANCE = 0.01


def material_reading(probs: Mapping[str, float], sensor: str = "material-classifier",
                     mapping: Mapping[str, str | None] | None = None, prior: Mapping[str, float] | None = None,
                     schema: "str | Schema" = "link", time: str | None = None) -> tuple[Reading, list[str]]:
    """(reading, unmapped labels). Probabilities must be numbers in [0, 1] summing to one (within
    0.01); anything else is a :class:`PerceptionError` naming the problem."""
    sch = load_schema(schema)
    if not isinstance(probs, Mapping) or not probs:
        raise PerceptionError(f"{sensor}: expected a non-empty {{label: probability}} mapping, got {probs!r}")
    for label, p in probs.items():
        if isinstance(p, bool) or not isinstance(p, (int, float)) or math.isnan(p) or not 0 <= p <= 1:
            raise PerceptionError(f"{sensor}: the probability of {label!r} is {p!r}; it must be a number in [0, 1]")
    total = float(sum(probs.values()))
    if abs(total - 1.0) > SUM_TOLERANCE:
        raise PerceptionError(f"{sensor}: probabilities sum to {total:.3f}, not 1; give the classifier's "
                              "full softmax output")
    mapping = {k.lower(): v for k, v in (mapping or {}).items()}
    lik: dict[str, float] = {}
    unmapped = []
    for label, p in probs.items():
        target = mapping.get(label.lower(), label) if label.lower() in mapping else label
        if target is None:
            unmapped.append(label)
            continue
        try:
            _, value = sch.canonical("material", target)
        except LinkKBError:
            unmapped.append(label)
            continue
        w = float(p)
        if prior is not None:
            q = prior.get(label)
            if q is None or q <= 0:
                raise PerceptionError(f"{sensor}: the prior of {label!r} is {q!r}; give a positive prior for every label")
            w /= float(q)
        lik[value] = lik.get(value, 0.0) + w
    if not any(w > 0 for w in lik.values()):
        raise PerceptionError(f"{sensor}: no probability on any ontology material "
                              f"(unmapped labels: {', '.join(unmapped) or 'none'})")
    reading = Reading("material", sensor, soft=likelihood(lik, "material"),
                      confidence=max(probs.values()), time=time,
                      detail={"probabilities": dict(probs), "unmapped": unmapped})
    return reading, unmapped
