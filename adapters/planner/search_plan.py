"""The order of places to visit that minimises the expected travel until the object is found.

With p_i the probability that the object is at place i (from ``kb.search``, renormalised over the
places this home has) and d the shortest-path travel cost between places, visiting in order
pi_1, pi_2, ... costs in expectation

    E[travel] = sum_k d(pi_(k-1), pi_k) * (1 - sum_(j<k) p_(pi_j))         (pi_0 = the start)

- each leg is paid only while the object has not been found yet. The exact minimum comes from
dynamic programming over subsets (Held-Karp style, O(2^n n^2)); places beyond ``exact_limit`` (the
least probable ones) are appended greedily by probability per unit of travel, and the whole order
is then improved by moving one place at a time to wherever it lowers the expected travel, until no
move does (from that order and from the all-greedy one, keeping the better). The exact part is optimal only for its own places visited first, so without that last
step a larger ``exact_limit`` could give a worse plan (the best order of 12 places, then the rest,
can cost more than the best of 10, then the rest: a low-probability place on the way belongs
early). The result is a local optimum, exact when every place fits in ``exact_limit``. Costs are in
the home's ``unit`` (metres for the example home).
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
    unit: str = ""                         # of the travel costs (the home's ``unit``: "m", "s", ...)

    def table(self) -> str:
        """The plan as text: the expected travel (in the home's unit) and each place with P(there |
        in this home) and the cumulative probability of having found it by then."""
        unit = f" {self.unit}" if self.unit else ""
        lines = [f"expected travel until found: {self.expected_cost:.1f}{unit}"
                 + (f"  (P(elsewhere) = {self.outside_home:.2f}, not in this home)" if self.outside_home > 1e-9 else ""),
                 " #  place                                   P      cumulative  (P: given it is in this home)"]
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
    plans = [order + _greedy(order[-1] if order else start, tail, prob, dist) for order in _exact(head, prob, dist, start)]
    cost = lambda o: expected_cost(o, prob, dist, start)  # noqa: E731
    starts = [min(plans, key=cost), _greedy(start, places, prob, dist)]
    order = min((_improved(o, prob, dist, start) for o in starts), key=cost)
    return SearchPlan(tuple(order), tuple(prob[k] for k in order), expected_cost(order, prob, dist, start),
                      outside, exact=not tail, unit=str(home.graph.get("unit", "")))


def _improved(order: list, prob: Mapping, dist, start) -> list:
    """``order`` after moving single places to cheaper positions until no move helps (a local optimum)."""
    best = expected_cost(order, prob, dist, start)
    better = True
    while better:
        better = False
        for i in range(len(order)):
            rest = order[:i] + order[i + 1:]
            for j in range(len(order)):
                if j == i:
                    continue
                cand = rest[:j] + [order[i]] + rest[j:]
                cost = expected_cost(cand, prob, dist, start)
                if cost < best - 1e-12:
                    order, best, better = cand, cost, True
                    break
            if better:
                break
    return order


def _greedy(here: Hashable, places: Sequence, prob: Mapping, dist) -> list:
    """``places`` in the order of most probability per unit of travel, from ``here`` on."""
    order, left = [], list(places)
    while left:
        nxt = max(left, key=lambda k: prob[k] / max(dist(here, k), 1e-9))
        order.append(nxt)
        left.remove(nxt)
        here = nxt
    return order


def _exact(places: list, prob: Mapping, dist, start) -> list[list]:
    """For each place the exact part could end at, the cheapest order of ``places`` ending there."""
    n = len(places)
    if n == 0:
        return [[]]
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
    orders = []
    for end in range(n):
        s, j, order = full - 1, end, []
        while j >= 0:
            order.append(places[j])
            s, j = s & ~(1 << j), int(back[s, j])
        orders.append(order[::-1])
    return orders
