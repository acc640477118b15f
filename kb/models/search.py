"""Object search for planners: ranked (room, location) pairs for a partial description.

``kb.search({"class": "cup", "material": "glass"})`` ranks every (room, location) pair by

- the chain-rule joint ``p(room | k) p(location | room, k)`` when the reasoner's joint is exact
  (``exact_joint``: LINK-AR, bayes) - mode ``"joint"``;
- the paper's product of marginals ``p(room | k) p(location | k)`` otherwise - mode ``"product"``.

A query that already gives the room ("from the kitchen") ranks locations in that room; one that gives
the location ranks rooms. The harness's object-search task measures both modes
(``linkkb evaluate --task object-search``; numbers in the README).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from linkkb.ontology import Distribution, Query, QueryError

MODES = ("auto", "joint", "product")


@dataclass(frozen=True)
class SearchHit:
    room: str
    location: str
    probability: float


@dataclass(frozen=True)
class SearchResult:
    hits: tuple[SearchHit, ...]
    mode: str                       # "joint" | "product" | "given-room" | "given-location"
    reasoner: str

    def __iter__(self):
        return iter(self.hits)

    def __len__(self) -> int:
        return len(self.hits)

    def table(self, k: int = 5) -> str:
        w = max([4] + [len(h.room) for h in self.hits[:k]])
        lines = [f"{'room':<{w}}  location{' ' * 16}prob", f"{'-' * w}  {'-' * 24}  -----"]
        lines += [f"{h.room:<{w}}  {h.location:<24}  {h.probability:.3f}" for h in self.hits[:k]]
        return "\n".join(lines)


def search(kb, query: "Query | Mapping[str, Any]", reasoner: "str | Any" = "link-ar", top_k: int | None = 10,
           mode: str = "auto", roles: tuple[str, str] = ("room", "location")) -> SearchResult:
    """Ranked (room, location) pairs for a query's known evidence (hard and soft)."""
    if mode not in MODES:
        raise QueryError(f"unknown search mode {mode!r}; use one of {', '.join(MODES)}")
    room_role, loc_role = roles
    known = list(query.known) if isinstance(query, Query) else list(Query.make(query, room_role).known)
    given = {kb.schema.role(r).name: v for r, v in known if isinstance(v, str)}
    model = kb.resolve_reasoner(reasoner)
    make = lambda targets: Query(tuple(known), tuple(targets))  # noqa: E731
    if room_role in given and loc_role in given:
        raise QueryError("the query already gives both the room and the location")
    if room_role in given:
        d = kb.answer_with(model, [make([loc_role])], None)[0]
        hits = [SearchHit(given[room_role], v, p) for v, p in d]
        return SearchResult(tuple(hits[:top_k] if top_k else hits), "given-room", model.name)
    if loc_role in given:
        d = kb.answer_with(model, [make([room_role])], None)[0]
        hits = [SearchHit(v, given[loc_role], p) for v, p in d]
        return SearchResult(tuple(hits[:top_k] if top_k else hits), "given-location", model.name)
    use_joint = mode == "joint" or (mode == "auto" and bool(getattr(model, "exact_joint", False)))
    if use_joint:
        d = kb.answer_with(model, [make([room_role, loc_role])], None)[0]
        pairs = [(v[0], v[1], p) for v, p in d]
    else:
        room, loc = kb.answer_with(model, [make([room_role]), make([loc_role])], None)
        pr, pl = np.asarray(room.probs), np.asarray(loc.probs)
        scores = pr[:, None] * pl[None, :]
        order = np.argsort(-scores, axis=None, kind="stable")
        pairs = [(room.values[i // len(pl)], loc.values[i % len(pl)], float(scores.flat[i])) for i in order]
    hits = [SearchHit(r, l, float(p)) for r, l, p in pairs if p > 0]
    return SearchResult(tuple(hits[:top_k] if top_k else hits), "joint" if use_joint else "product", model.name)


def as_distribution(result: SearchResult) -> Distribution:
    return Distribution.from_scores(("room", "location"), [(h.room, h.location) for h in result.hits],
                                    np.array([h.probability for h in result.hits]), result.reasoner)
