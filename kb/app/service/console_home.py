"""The home as the console draws it: rooms holding their locations, shaded by the probability that
one known object is there now (or at a chosen time), with the planner's search order on top.

The places come from what the KB knows: every (room, location) pair its observations saw, plus the
planner's home (:func:`linkkb.adapters.planner.example_home`: rooms, doors and furniture with
travel costs) when the schema names its rooms and locations. The search order is the planner's
(:func:`linkkb.adapters.planner.plan_search`) over that home; a schema whose places the planner's
home does not name gets the places and their shading but no order (no doors are known).
"""

from __future__ import annotations

from typing import Any

SHOWN = 0.01          # a location the data never saw in a room is drawn there once it holds this much


def planner_home(schema: Any) -> Any:
    """The planner's home graph if every room and location in it is a value of ``schema``, else None."""
    from linkkb.adapters.planner import example_home

    if not {"room", "location"} <= set(schema.role_names):
        return None
    home = example_home()
    rooms = set(schema.roles[schema.role_id("room")].values)
    locations = set(schema.roles[schema.role_id("location")].values)
    for node, data in home.nodes(data=True):
        if data.get("kind") == "area" and node not in rooms:
            return None
        if data.get("kind") == "place" and node[1] not in locations:
            return None
    return home


def home_view(kb: Any, object_id: str, at: str | None, reasoner: str, seen: dict[tuple[str, str], int]) -> dict:
    """Rooms with their locations and ``P(object there)``, the doors and the planner's order."""
    from linkkb.adapters.planner import plan_search
    from linkkb.adapters.planner.known_object import known_object_places

    probs = known_object_places(kb, object_id, at=at, reasoner=reasoner)
    home = planner_home(kb.schema)
    in_home = {n for n, d in home.nodes(data=True) if d.get("kind") == "place"} if home is not None else set()
    pairs = set(seen) | in_home | {k for k, p in probs.items() if p >= SHOWN}
    rooms: dict[str, list] = {}
    for room, loc in sorted(pairs):
        rooms.setdefault(room, []).append({"location": loc, "probability": float(probs.get((room, loc), 0.0)),
                                           "seen": int(seen.get((room, loc), 0)),
                                           "in_home": (room, loc) in in_home})
    room_p: dict[str, float] = {}
    for (room, _), p in probs.items():
        room_p[room] = room_p.get(room, 0.0) + float(p)
    out_rooms = [{"room": r, "probability": room_p.get(r, 0.0),
                  "locations": sorted(locs, key=lambda x: -x["probability"])}
                 for r, locs in sorted(rooms.items(), key=lambda kv: -room_p.get(kv[0], 0.0))]
    plan, doors, start = None, [], None
    if home is not None:
        start = home.graph.get("start")
        doors = [{"a": a, "b": b, "cost": float(d["weight"])} for a, b, d in home.edges(data=True)
                 if not isinstance(a, tuple) and not isinstance(b, tuple)]
        try:
            p = plan_search(home, probs)
            plan = {"order": [{"room": r, "location": loc, "probability": float(q)}
                              for (r, loc), q in zip(p.order, p.probabilities)],
                    "expected_cost": float(p.expected_cost), "outside_home": float(p.outside_home),
                    "exact": bool(p.exact)}
        except ValueError as e:                              # no probability on any place of the home
            plan = {"order": [], "expected_cost": None, "outside_home": 1.0, "exact": False, "note": str(e)}
    return {"object_id": object_id, "at": at, "rooms": out_rooms, "doors": doors, "start": start, "plan": plan,
            "home": "the planner's home (rooms, doors, furniture)" if home is not None else None}
