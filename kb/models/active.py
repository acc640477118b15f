"""Active perception (the LINK paper's future work): which sensing action to take next.

Each action reveals one role at a cost (a thermometer reveals temperature, a spectrometer material,
lifting reveals weight). For a target role T and what is known k, the expected information gain of
revealing role A is

    EIG(A) = H(T | k) - sum_a P(A = a | k) H(T | k, A = a)

with every distribution from the reasoner (two batched calls: P(A | k) for all actions, then
P(T | k, A = a) for every action value). The chosen action maximises EIG / cost. For a multi-valued A
(color) the reasoner's "which further value" answer stands in for the set, an approximation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from linkkb.ontology import Query, QueryError

from linkkb.arguments import mapping_arg
from linkkb.facts.core import Facts
from linkkb.models.cache import ModelCache


@dataclass(frozen=True)
class ActionScore:
    role: str
    cost: float
    gain: float                  # expected information gain about the target, in bits
    gain_per_cost: float


@dataclass(frozen=True)
class ObservationPlan:
    """The ranked actions (best first) and the target's current entropy."""

    target: str
    entropy: float
    ranked: tuple[ActionScore, ...]

    @property
    def best(self) -> ActionScore | None:
        return self.ranked[0] if self.ranked else None


def entropy(p: np.ndarray) -> float:
    p = np.asarray(p, dtype=np.float64)
    p = p[p > 0]
    return float(-(p * np.log2(p)).sum()) if len(p) else 0.0


def next_best_observation(facts: Facts, models: ModelCache, known: "Mapping | Query", target: str, actions: Mapping[str, float],
                          reasoner: "str | Any | None" = None) -> ObservationPlan:
    """Rank ``actions`` (role -> cost > 0) by expected information gain about ``target`` per cost.
    Roles already known or equal to the target are not candidates."""
    model = models.resolve(reasoner)
    base = list(known.known) if isinstance(known, Query) else list(Query.make(known, target).known)
    t = facts.schema.role(target).name
    have = {facts.schema.role(r).name for r, _ in base}
    costs: dict[str, float] = {}
    for role, cost in mapping_arg(actions, "actions", "a mapping of role -> cost", QueryError).items():
        name = facts.schema.role(role).name
        c = float(cost)
        if not np.isfinite(c) or c <= 0:
            raise QueryError(f"the cost of observing {name!r} is {cost!r}; costs must be positive numbers")
        if name != t and name not in have:
            costs[name] = c
    if not costs:
        raise QueryError("no action left: every action's role is known or is the target")
    roles = list(costs)
    first = models.answer(model, [Query(tuple(base), (t,))] + [Query(tuple(base), (r,)) for r in roles], None)
    h0 = entropy(first[0].probs)
    branches: list[tuple[int, float, Query]] = []
    for i, (role, d) in enumerate(zip(roles, first[1:])):
        for v, p in d:
            if p > 0:
                branches.append((i, p, Query(tuple(base) + ((role, v),), (t,))))
    answers = models.answer(model, [b[2] for b in branches], None) if branches else []
    expected = np.zeros(len(roles))
    for (i, p, _), d in zip(branches, answers):
        expected[i] += p * entropy(d.probs)
    scores = [ActionScore(r, costs[r], max(0.0, h0 - float(expected[i])), max(0.0, h0 - float(expected[i])) / costs[r])
              for i, r in enumerate(roles)]
    scores.sort(key=lambda s: (-s.gain_per_cost, s.cost, s.role))
    return ObservationPlan(t, h0, tuple(scores))
