"""The vocabulary and the role template of the product worlds (``linkkb.ontology.generators.products``).

Role names and their first values are LINK's (the paper's Table 2; price, weight and size are
``*_band`` here, since LINK's raw files hold those three as numeric readings); a world draws how many values
each role has, and values beyond the paper's list are numbered (``location_047``). The template says,
for each role, its level (fixed by the product, or drawn afresh for each situated instance), whether
it is multi-valued, its range of cardinalities and which roles may be its parent: the dependencies
the paper's examples describe (glass -> transparent and fragile, room -> location, location ->
dampness, material -> colour).
"""

from __future__ import annotations

from dataclasses import dataclass

PAPER_VALUES: dict[str, tuple[str, ...]] = {
    "class": ("bottle", "bowl", "box", "brush", "can", "cup", "fork", "ladle", "pan", "spatula", "sponge",
              "jar", "plate", "mug", "kettle", "knife", "spoon", "tray", "vase", "basket", "bucket", "glass",
              "lid", "towel"),
    "material": ("ceramic", "foam", "glass", "metal", "paper", "plastic", "porcelain", "wood", "silicone",
                 "bamboo", "fabric", "stone"),
    "transparency": ("opaque", "translucent", "transparent"),
    "dimension": ("big", "deep", "long", "narrow", "shallow", "short", "small", "thick", "thin", "wide"),
    "physical_property": ("absorbent", "compressible", "elastic", "fragile", "hard", "soft"),
    "shape": ("angular", "blunt", "curved", "flat", "forked", "hollow", "irregular", "sharp", "straight"),
    "temperature": ("cold", "hot", "room_temperature"),
    "fullness": ("empty", "full", "half"),
    "dampness": ("damp", "dry", "wet"),
    "cleanliness": ("clean", "dirty", "normal"),
    "price_band": ("cheap", "medium", "expensive"),
    "weight_band": ("light", "medium", "heavy"),
    "size_band": ("small", "medium", "large"),
    "room": ("balcony", "bathroom", "bedroom", "childs_room", "closet", "dining_room", "garage", "kitchen",
             "laundry", "living_room", "study"),
    "color": ("black", "blue", "bronze", "brown", "clear", "colorful", "gold", "green", "orange", "pink",
              "purple", "red", "silver", "white", "yellow"),
    "location": ("in_bag", "in_basket", "in_bathtub", "in_bin", "in_box", "in_bucket", "in_cabinet",
                 "in_cooler", "on_bathtub", "on_bed", "on_bench", "on_bookshelf"),
}


@dataclass(frozen=True)
class RoleTemplate:
    """How a world may draw one role."""

    name: str
    level: str                       # "object" (fixed per product) or "situation" (per situated instance)
    values: tuple[int, int]          # range of the number of values (inclusive)
    multi: bool = False              # multi-valued (independent presences, at least one value)
    parents: tuple[str | None, ...] = (None,)     # candidate parents (None: the class alone)
    optional: bool = True            # a world may leave the role out
    containers_only: bool = False    # reported only for container classes (LINK's fullness)


# In topological order: a parent is always listed before its children.
TEMPLATE: tuple[RoleTemplate, ...] = (
    RoleTemplate("material", "object", (4, 12), optional=False),
    RoleTemplate("size_band", "object", (3, 5)),
    RoleTemplate("transparency", "object", (3, 3), parents=("material",)),
    RoleTemplate("color", "object", (8, 18), multi=True, parents=("material", None), optional=False),
    RoleTemplate("physical_property", "object", (4, 8), multi=True, parents=("material",)),
    RoleTemplate("dimension", "object", (6, 12), multi=True, parents=("size_band", None)),
    RoleTemplate("shape", "object", (6, 12), multi=True, parents=(None, "size_band")),
    RoleTemplate("weight_band", "object", (3, 5), parents=("size_band", "material")),
    RoleTemplate("price_band", "object", (3, 5), parents=("material", "size_band", None)),
    RoleTemplate("brand", "object", (8, 30)),
    RoleTemplate("room", "situation", (6, 14), optional=False),
    RoleTemplate("location", "situation", (30, 120), parents=("room",), optional=False),
    RoleTemplate("cleanliness", "situation", (3, 4), parents=("location", "room", None)),
    RoleTemplate("dampness", "situation", (3, 4), parents=("location", "material", "cleanliness")),
    RoleTemplate("temperature", "situation", (3, 4), parents=("location", "room", None)),
    RoleTemplate("fullness", "situation", (3, 4), parents=("location", "cleanliness", None),
                 containers_only=True),
)


def value_names(role: str, k: int) -> list[str]:
    """``k`` value names of ``role``: the paper's first, then ``<role>_<j>``."""
    known = list(PAPER_VALUES.get(role, ()))[:k]
    width = len(str(k - 1))
    return known + [f"{role}_{j:0{width}d}" for j in range(len(known), k)]
