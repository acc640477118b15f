"""The order of places to visit that minimises the expected travel until the object is found.

With p_i the probability that the object is at place i (from ``kb.search``, renormalised over the
places this home has) and d the shortest-path travel cost between places, visiting in order
pi_1, pi_2, ... costs in expectation

    E[travel] = sum_k d(pi_(k-1), pi_k) * (1 - sum_(j<k) p_(pi_j))         (pi_0 = the start)

- each leg is paid only while the object has not been found yet. The exact minimum comes from
dynamic programming over subsets (Held-Karp style, O(2^n n^2)); places beyond ``exact_limit`` (the
least probable ones) are appended greedily by probability per unit of travel.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Hashable, Mapping, Sequence

import networkx as nx
import numpy as np


@dataclass(frozen=True)
class SearchPlan:
    order: tuple[Hashable, ...]            # places to visit, first to last
    probabilities: tuple[float, ...]       # P(object there | it is in this home)
    expected_cost: float
    outside_home: float                    # KB probability mass on places this home does not have
    exact: bool

    def table(self) -> str:
        lines = [f"expected travel until found: {self.expected_cost:.1f}"
                 + (f"  (P(elsewhere) = {self.outside_home:.2f}, not in this home)" if self.outside_home > 1e-9 else ""),
                 " #  place                                   P      cumulative"]
        cum = 0.0
        for i, (place, p) in enumerate(zip(self.order, self.probabilities), 1):
            cum += p
            name = " / ".join(place) if isinstance(place, tuple) else str(place)
            lines.append(f"{i:>2}  {name:<38}  {p:.3f}  {cum:.3f}")
        return "\n".join(lines)


def expected_cost(order: Sequence[Hashable], prob: Mapping[Hashable, float], dist, start: Hashable) -> float:
    """E[travel] of visiting ``order`` (``dist(a, b)`` the travel cost)."""
    total, found, here = 0.0, 0.0, start
    for place in order:
        total += dist(here, place) * (1.0 - found)
        found += prob[place]
        here = place
    return total


def plan_search(home: nx.Graph, probabilities: Mapping[tuple[str, str], float], start: Hashable | None = None,
                exact_limit: int = 12) -> SearchPlan:
    """Plan the search over ``home`` (see ``home.py``) for ``{(room, location): probability}``."""
    start = home.graph.get("start") if start is None else start
    if start not in home:
        raise ValueError(f"start {start!r} is not a place of the home")
    places = [k for k, p in probabilities.items() if p > 0 and k in home]
    outside = float(sum(p for k, p in probabilities.items() if k not in home))
    mass = float(sum(probabilities[k] for k in places))
    if not places or mass <= 0:
        raise ValueError("no probability on any place of this home")
    prob = {k: float(probabilities[k]) / mass for k in places}
    places.sort(key=lambda k: -prob[k])
    nodes = [start] + places
    lengths = {a: nx.single_source_dijkstra_path_length(home, a, weight="weight") for a in nodes}
    dist = lambda a, b: lengths[a][b]  # noqa: E731
    head, tail = places[:exact_limit], places[exact_limit:]
    order = _exact(head, prob, dist, start)
    here, left = (order[-1] if order else start), list(tail)
    while left:                                     # greedy: most probability per unit of travel
        nxt = max(left, key=lambda k: prob[k] / max(dist(here, k), 1e-9))
        order.append(nxt)
        left.remove(nxt)
        here = nxt
    return SearchPlan(tuple(order), tuple(prob[k] for k in order), expected_cost(order, prob, dist, start),
                      outside, exact=not tail)


def _exact(places: list, prob: Mapping, dist, start) -> list:
    n = len(places)
    if n == 0:
        return []
    p = np.array([prob[k] for k in places])
    d0 = np.array([dist(start, k) for k in places])
    d = np.array([[dist(a, b) for b in places] for a in places])
    full = 1 << n
    mass = np.zeros(full)
    for s in range(1, full):
        low = (s & -s).bit_length() - 1
        mass[s] = mass[s & (s - 1)] + p[low]
    f = np.full((full, n), np.inf)
    back = np.full((full, n), -1, dtype=np.int64)
    for j in range(n):
        f[1 << j, j] = d0[j]
    for s in range(1, full):
        remaining = 1.0 - mass[s]
        for j in range(n):
            if not (s >> j) & 1 or not np.isfinite(f[s, j]):
                continue
            for k in range(n):
                if (s >> k) & 1:
                    continue
                t = s | (1 << k)
                c = f[s, j] + d[j, k] * remaining
                if c < f[t, k]:
                    f[t, k] = c
                    back[t, k] = j
    s, j = full - 1, int(np.argmin(f[full - 1]))
    order = []
    while j >= 0:
        order.append(places[j])
        s, j = s & ~(1 << j), int(back[s, j])
    return order[::-1]
