"""A site as a networkx graph: areas joined by doors, places inside areas, travel costs (metres or
seconds) on the edges. Areas and places are the values of the schema's two place roles (a home's
rooms and locations, a warehouse's zones and slots); a place node is the tuple ``(area, place)``
with the ontology's value names, so KB answers (``kb.search`` hits, known-object places) map onto
it directly."""

from __future__ import annotations

from typing import Mapping

import networkx as nx

#: A small apartment used by the examples: rooms, doors (cost) and the furniture in each room (cost
#: from the room's centre). Costs are metres.
EXAMPLE = {
    "start": "living_room",
    "unit": "m",
    "doors": [("living_room", "kitchen", 4.0), ("living_room", "dining_room", 3.0), ("kitchen", "dining_room", 3.0),
              ("living_room", "bedroom", 6.0), ("bedroom", "bathroom", 3.0), ("living_room", "bathroom", 7.0),
              ("kitchen", "laundry", 4.0), ("living_room", "study", 5.0), ("living_room", "balcony", 3.0)],
    "furniture": {
        "kitchen": {"in_sink": 1.5, "on_counter": 1.0, "in_cabinet": 1.5, "in_dishwasher": 2.0, "in_fridge": 2.5,
                    "on_dish_rack": 1.5, "on_windowsill": 2.0, "in_drawer": 1.0},
        "dining_room": {"on_dining_table": 1.0, "on_sideboard": 2.0, "in_china_cabinet": 2.5},
        "living_room": {"on_coffee_table": 1.0, "on_sofa": 1.5, "on_tv_stand": 2.5, "on_bookshelf": 3.0,
                        "on_windowsill": 3.0},
        "bedroom": {"on_nightstand": 1.5, "on_dresser": 2.0, "on_bed": 1.0},
        "bathroom": {"on_bathroom_counter": 1.0, "in_bathtub": 1.5, "in_bathroom_cabinet": 1.0},
        "laundry": {"in_washing_machine": 1.0, "on_laundry_shelf": 1.5},
        "study": {"on_desk": 1.0, "on_study_shelf": 2.0},
        "balcony": {"on_patio_table": 1.5},
    },
}


def home_from_dict(spec: Mapping) -> nx.Graph:
    """Build a site graph from ``{"start": area, "unit": "m", "doors": [(a, b, cost)], "furniture": {area:
    {place: cost}}}`` (``furniture`` holds each area's places with their cost from the area's centre;
    ``unit`` names the unit of the costs, shown with plans)."""
    g = nx.Graph()
    for room in spec["furniture"]:
        g.add_node(room, kind="area")
    for a, b, cost in spec["doors"]:
        if cost <= 0:
            raise ValueError(f"door {a}-{b} has cost {cost}; travel costs must be positive")
        g.add_edge(a, b, weight=float(cost))
    for room, places in spec["furniture"].items():
        for loc, cost in places.items():
            if cost <= 0:
                raise ValueError(f"{room}/{loc} has cost {cost}; travel costs must be positive")
            g.add_node((room, loc), kind="place")
            g.add_edge(room, (room, loc), weight=float(cost))
    if not nx.is_connected(g):
        raise ValueError("the home graph is not connected: some place cannot be reached")
    g.graph["start"] = spec.get("start", next(iter(spec["furniture"])))
    g.graph["unit"] = str(spec.get("unit", ""))
    return g


def example_home() -> nx.Graph:
    return home_from_dict(EXAMPLE)
