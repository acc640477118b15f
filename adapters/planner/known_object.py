"""Plan the search for a *known* object: start from the places its history predicts.

Why: "bring me the mug I used this morning" is about one object the KB has seen. Its predicted
place now - a value of each of the schema's place roles, a home's room and location
(:meth:`linkkb.knowledge_base.KnowledgeBase.ask` with ``object=``) - replaces the class-level habits
of ``kb.search``; the joint over the place roles is taken as the product of their predictives (the
temporal reasoner answers each role on its own), renormalised by the planner over the places the
site has.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, Hashable

import networkx as nx

from .search_plan import SearchPlan, plan_search


def known_object_places(kb: Any, object_id: object, at: object = None, reasoner: str = "cooccur"
                        ) -> dict[tuple[str, ...], float]:
    """``{(room, location): P}`` for the known object at ``at``: one value per place role of the
    schema (outermost first), P the product of the roles' predictives."""
    dists = [[(v, p) for v, p in kb.ask({}, role, object=object_id, at=at, reasoner=reasoner) if p > 0]
             for role in kb.schema.domain.place_roles]
    out: dict[tuple[str, ...], float] = {}
    for combo in itertools.product(*dists):
        out[tuple(v for v, _ in combo)] = math.prod(p for _, p in combo)
    return out


def plan_known_object(home: nx.Graph, kb: Any, object_id: object, at: object = None, reasoner: str = "cooccur",
                      start: Hashable | None = None) -> SearchPlan:
    """The search order over ``home`` for a known object (see :func:`plan_search`)."""
    return plan_search(home, known_object_places(kb, object_id, at, reasoner), start)
