"""Object search for planners: ranked places (the schema's search targets) for a partial description.

The schema says what a search ranks (``lk:searchTargets``, default its place roles; a household's
room x location). ``kb.search({"class": "cup", "material": "glass"})`` ranks every combination of the
targets' values by

- the chain-rule joint (``p(room | k) p(location | room, k)`` in a household) when the reasoner's
  joint is exact (``exact_joint``: LINK-AR, bayes) - mode ``"joint"``;
- the paper's product of marginals (``p(room | k) p(location | k)``) otherwise - mode ``"product"``.

A query that already gives some targets ("from the kitchen") ranks the others with those fixed (mode
``"given-<role>"``). The harness's object-search task measures both modes
(``linkkb evaluate --task object-search``; numbers in the README).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from linkkb.ontology import Query, QueryError

from linkkb.facts.core import Facts
from linkkb.models.cache import ModelCache

MODES = ("auto", "joint", "product")


@dataclass(frozen=True)
class SearchHit:
    """One place to look: a value of each search target (in the targets' order) and its probability."""

    roles: tuple[str, ...]
    values: tuple[str, ...]
    probability: float

    @property
    def place(self) -> dict[str, str]:
        """Role -> value (``{"room": "kitchen", "location": "in sink"}``)."""
        return dict(zip(self.roles, self.values))

    def __getitem__(self, role: str) -> str:
        return self.place[role]

    def as_dict(self) -> dict[str, Any]:
        return {**self.place, "probability": float(self.probability)}


@dataclass(frozen=True)
class SearchResult:
    hits: tuple[SearchHit, ...]
    mode: str                       # "joint" | "product" | "given-<role>[+<role>]" | "marginal"
    reasoner: str
    roles: tuple[str, ...] = ()

    def __iter__(self):
        return iter(self.hits)

    def __len__(self) -> int:
        return len(self.hits)

    def table(self, k: int = 5) -> str:
        widths = [max([len(r)] + [len(h.values[i]) for h in self.hits[:k]]) for i, r in enumerate(self.roles)]
        row = lambda cells: "  ".join(f"{c:<{w}}" for c, w in zip(cells, widths))  # noqa: E731
        lines = [row(self.roles) + "  prob", row(["-" * w for w in widths]) + "  -----"]
        lines += [row(h.values) + f"  {h.probability:.3f}" for h in self.hits[:k]]
        return "\n".join(lines)


def search(facts: Facts, models: ModelCache, query: "Query | Mapping[str, Any]", reasoner: "str | Any | None" = None, top_k: int | None = 10,
           mode: str = "auto", roles: Sequence[str] | None = None) -> SearchResult:
    """Ranked combinations of the search targets (``roles``; None: the schema's
    ``domain.search_targets``) for a query's known evidence (hard and soft)."""
    if mode not in MODES:
        raise QueryError(f"unknown search mode {mode!r}; use one of {', '.join(MODES)}")
    targets = tuple(facts.schema.role(r).name for r in (facts.schema.domain.search_targets if roles is None else roles))
    if not targets:
        raise QueryError(f"schema {facts.schema.name!r} declares no search targets (lk:searchTargets or "
                         f"lk:placeRoles); give the roles to rank")
    known = list(query.known) if isinstance(query, Query) else list(Query.make(query, targets[0]).known)
    given = {facts.schema.role(r).name: v for r, v in known if isinstance(v, str)}
    free = [r for r in targets if r not in given]
    if not free:
        raise QueryError(f"the query already gives every search target ({', '.join(targets)})")
    model = models.resolve(reasoner)
    make = lambda ts: Query(tuple(known), tuple(ts))  # noqa: E731

    def hit(free_values: Sequence[str], p: float) -> SearchHit:
        chosen = dict(zip(free, free_values))
        return SearchHit(targets, tuple(given[r] if r in given else chosen[r] for r in targets), float(p))

    if len(free) == 1:
        d = models.answer(model, [make(free)], None)[0]
        hits = [hit([v], p) for v, p in d]
        fixed = [r for r in targets if r in given]
        how = "given-" + "+".join(fixed) if fixed else "marginal"      # one target: its own distribution
        return SearchResult(tuple(hits[:top_k] if top_k else hits), how, model.name, targets)
    use_joint = mode == "joint" or (mode == "auto" and bool(getattr(model, "exact_joint", False)))
    if use_joint:
        d = models.answer(model, [make(free)], None)[0]
        scored = [(tuple(v), float(p)) for v, p in d]
    else:
        marginals = models.answer(model, [make([r]) for r in free], None)
        scores = np.ones(())
        for m in marginals:
            scores = np.multiply.outer(scores, np.asarray(m.probs))
        order = np.argsort(-scores, axis=None, kind="stable")
        scored = [(tuple(m.values[i] for m, i in zip(marginals, np.unravel_index(j, scores.shape))),
                   float(scores.flat[j])) for j in order]
    hits = [hit(v, p) for v, p in scored if p > 0]
    how = ("joint" if use_joint else "product") if not given.keys() & set(targets) else (
        ("joint" if use_joint else "product") + "-given-" + "+".join(r for r in targets if r in given))
    return SearchResult(tuple(hits[:top_k] if top_k else hits), how, model.name, targets)
