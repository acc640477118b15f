"""Plan the search for a *known* object: start from the places its history predicts.

Why: "bring me the mug I used this morning" is about one object the KB has seen. Its predicted
place now - a value of each of the schema's place roles, a home's room and location
(:meth:`linkkb.knowledge_base.KnowledgeBase.ask` with ``object=``) - replaces the class-level habits
of ``kb.search``; the place is object memory's joint place (``kb.ask`` with all place roles as
targets, :mod:`linkkb.memory.places`), renormalised by the planner over the places the site has.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Hashable

import networkx as nx

from .search_plan import SearchPlan, plan_search

if TYPE_CHECKING:
    from linkkb.protocol import KnowledgeBaseAPI


def known_object_places(kb: "KnowledgeBaseAPI", object_id: object, at: object = None, reasoner: str | None = None
                        ) -> dict[tuple[str, ...], float]:
    """``{(room, location): P}`` for the known object at ``at``: one value per place role of the
    schema (outermost first), P the object memory's joint place (a place one role at a time would
    pair places that do not go together and spread a recent sighting over every room)."""
    roles = list(kb.schema.domain.place_roles)
    if len(roles) == 1:
        return {(v,): p for v, p in kb.ask({}, roles[0], object=object_id, at=at, reasoner=reasoner) if p > 0}
    joint = kb.ask({}, roles, object=object_id, at=at, reasoner=reasoner)
    return {tuple(v): p for v, p in joint if p > 0}


def plan_known_object(home: nx.Graph, kb: "KnowledgeBaseAPI", object_id: object, at: object = None, reasoner: str | None = None,
                      start: Hashable | None = None) -> SearchPlan:
    """The search order over ``home`` for a known object (see :func:`plan_search`)."""
    return plan_search(home, known_object_places(kb, object_id, at, reasoner), start)
