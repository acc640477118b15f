"""The home (or any site) as the console draws it: the areas of the schema's outer place role (rooms)
holding the places of its inner one (locations), shaded by the probability that one known object is
there now (or at a chosen time), with the planner's search order on top.

The place structure comes from the schema (``schema.domain.place_roles``, outermost first) and what
the KB knows: every (area, place) pair its observations saw, plus the planner's home
(:func:`linkkb.adapters.planner.example_home`: rooms, doors and furniture with travel costs) when
the schema names its areas and places. The search order is the planner's
(:func:`linkkb.adapters.planner.plan_search`) over that home; a schema whose places the planner's
home does not name gets the places and their shading but no order (no doors are known).
"""

from __future__ import annotations

from typing import Any

SHOWN = 0.01          # a place the data never saw in an area is drawn there once it holds this much


def planner_home(schema: Any) -> Any:
    """The planner's home graph if every area and place in it is a value of ``schema``'s two place
    roles, else None."""
    from linkkb.adapters.planner import example_home

    roles = schema.domain.place_roles
    if len(roles) != 2:
        return None
    home = example_home()
    areas, places = (set(schema.roles[schema.role_id(r)].values) for r in roles)
    for node in home.nodes:                            # a place node is the tuple (area, place)
        if (node[1] not in places or node[0] not in areas) if isinstance(node, tuple) else node not in areas:
            return None
    return home


def _plan(home: Any, probs: dict) -> dict:
    from linkkb.adapters.planner import plan_search

    try:
        p = plan_search(home, probs)
    except ValueError as e:                              # no probability on any place of the home
        return {"order": [], "expected_cost": None, "outside_home": 1.0, "exact": False, "note": str(e)}
    return {"order": [{"place": list(k), "probability": float(q)} for k, q in zip(p.order, p.probabilities)],
            "expected_cost": float(p.expected_cost), "outside_home": float(p.outside_home), "exact": bool(p.exact)}


def home_view(kb: Any, object_id: str, at: str | None, reasoner: str | None, seen: dict[tuple, int]) -> dict:
    """Areas with their places and ``P(object there)``, the doors and the planner's order."""
    from linkkb.adapters.planner.known_object import known_object_places
    from linkkb.ontology import QueryError

    roles = list(kb.schema.domain.place_roles)
    if len(roles) != 2:
        raise QueryError(f"the home view draws two place roles (an area holding places); the schema "
                         f"{kb.schema.name!r} declares {len(roles)}: {', '.join(roles) or 'none'}")
    probs = known_object_places(kb, object_id, at=at, reasoner=reasoner)
    home = planner_home(kb.schema)
    in_home = {n for n in home.nodes if isinstance(n, tuple)} if home is not None else set()
    pairs = set(seen) | in_home | {k for k, p in probs.items() if p >= SHOWN}
    areas: dict[str, list] = {}
    for area, place in sorted(pairs):
        areas.setdefault(area, []).append({"name": place, "probability": float(probs.get((area, place), 0.0)),
                                           "seen": int(seen.get((area, place), 0)),
                                           "in_home": (area, place) in in_home})
    area_p: dict[str, float] = {}
    for (area, _), p in probs.items():
        area_p[area] = area_p.get(area, 0.0) + float(p)
    out = [{"name": a, "probability": area_p.get(a, 0.0), "places": sorted(ps, key=lambda x: -x["probability"])}
           for a, ps in sorted(areas.items(), key=lambda kv: -area_p.get(kv[0], 0.0))]
    plan, doors, start = None, [], None
    if home is not None:
        start = home.graph.get("start")
        doors = [{"a": a, "b": b, "cost": float(d["weight"])} for a, b, d in home.edges(data=True)
                 if not isinstance(a, tuple) and not isinstance(b, tuple)]
        plan = _plan(home, probs)
    return {"object_id": object_id, "at": at, "roles": roles, "areas": out, "doors": doors, "start": start,
            "plan": plan, "home": "the planner's home (rooms, doors, furniture)" if home is not None else None}
