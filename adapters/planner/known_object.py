"""Plan the search for a *known* object: start from the places its history predicts.

Why: "bring me the mug I used this morning" is about one object the KB has seen. Its predicted
room and location now (:meth:`linkkb.knowledge_base.KnowledgeBase.ask` with ``object=``) replace
the class-level habits of ``kb.search``; the joint over (room, location) is taken as the product
of the two predictives (the temporal reasoner answers each role on its own), renormalised by the
planner over the places the home has.
"""

from __future__ import annotations

from typing import Any, Hashable

import networkx as nx

from .search_plan import SearchPlan, plan_search


def known_object_places(kb: Any, object_id: object, at: object = None, reasoner: str = "cooccur"
                        ) -> dict[tuple[str, str], float]:
    """``{(room, location): P}`` for the known object at ``at`` (product of the two predictives)."""
    room = kb.ask({}, "room", object=object_id, at=at, reasoner=reasoner)
    loc = kb.ask({}, "location", object=object_id, at=at, reasoner=reasoner)
    return {(r, l): pr * pl for r, pr in room if pr > 0 for l, pl in loc if pl > 0}


def plan_known_object(home: nx.Graph, kb: Any, object_id: object, at: object = None, reasoner: str = "cooccur",
                      start: Hashable | None = None) -> SearchPlan:
    """The search order over ``home`` for a known object (see :func:`plan_search`)."""
    return plan_search(home, known_object_places(kb, object_id, at, reasoner), start)
