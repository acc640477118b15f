"""The built-in household world: a documented discrete Bayesian network over the LINK schema.

Why: the LINK data set cannot be shipped, and a generator with known parameters gives every reasoner an
exact, Bayes-optimal ceiling (``reasoners/bayes.py``). The world has LINK's scale and shape: 11 classes,
98 physical objects (about 9 a class; at least 8 and on average 15 instances each), 1457 situated
instances, multi-valued color / dimension / physical_property / shape, fullness for containers only,
price / weight / size drawn as continuous readings and binned by LINK's percentile rule.

The network (one physical object, then each of its situated instances)
---------------------------------------------------------------------
Object level (shared by all instances of an object)::

    C  class                      uniform prior (the shipped world draws classes stratified)
    M  material        | C        sparse hand-made table (2-5 plausible materials a class)
    T  transparency    | M
    color              | C, M     multi-valued: independent Bernoullis, conditioned on >= 1 present
    physical_property  | C, M     multi-valued, same construction
    shape              | C        multi-valued, same construction
    price reading      | C, M     log-normal (USD); binned cheap / medium / expensive
    size reading       | C        x*y*z, each side log-normal (m); binned small / medium / large = S
    dimension          | C, S     multi-valued, same construction ("big" goes with a large size bin)
    weight reading     | C, M, S  log-normal (kg);  binned light / medium / heavy

Instance level (drawn afresh, independently, for every situated instance of the object)::

    A  activity (latent) | C      stored, in_use, being_washed, drying, waiting_dirty, chilled, packed
    room, location       | C, A   one log-linear joint over (room, location) (see below)
    temperature          | C, A
    fullness             | C, A   containers only (bottle, bowl, box, can, cup, pan); others lack the role
    dampness             | C, A
    cleanliness          | C, A

How the CPTs are made: every table is a softmax (or, for multi-valued roles, a sigmoid) of a small
additive logit built from hand-written affinities (``_MATERIALS``, ``_COLOR_BY_MATERIAL``, ...; a
multi-valued value without any affinity is present only rarely, logit ``SPURIOUS``), plus a seeded
Gaussian jitter (``param_seed``, sd ``JITTER``) so that no table is exactly hand-tidy. The factors
are low-rank on purpose (a few main effects per child, no free table over all parent combinations)
so that a reasoner can learn them from about a thousand instances of about seventy objects.

Location is the n-ary part. Each location lists the rooms it is in, the activities it serves and the
classes it takes (``_LOCATIONS``); ``logit(room, location | C, A) = u[C, room] + fit_room + fit_act +
fit_class + jitter``, where a fit term is 0 when the location lists the room / activity / class and
``-MISFIT`` otherwise. So P(location | class, room, activity) concentrates on the few locations that fit
all three, and the activity, which sets dampness, cleanliness, fullness and temperature too, is only
recoverable from the instance-level evidence. The same activity logit tables carry the mutable
roles, so e.g. "wet + dirty + kitchen" points at ``in_sink``, which class alone cannot tell.

Readings: log price = log(base[C] * mat[M]) + N(0, sd); log weight = log(base[C] * mat[M] *
mult[S]) + N(0, sd); size is the product of three log-normal sides. Dimension and weight depend on
the size BIN (an observed role), so the size edges are fixed first: the generator draws every
object's size, takes the percentile edges, then draws dimension and weight. The bins use LINK's
rule: the 33rd and 66th percentile (numpy, linear) of the readings over all situated instances,
strict ``<``. The shipped edges are written into
``ontology/link.ttl`` (``lk:binEdges``) and ``ontology/data/household.json``.

Regenerate the shipped data (byte-identical)::

    python -m linkkb.ontology.generators.household --seed 0 --out ontology/data/household.jsonl
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ..jsonl import read_jsonl, write_jsonl
from ..schema import Schema, load_schema, portable_reading
from ..types import Observation

GENERATOR_VERSION = "1.0"
DATA_DIR = Path(__file__).parent.parent / "data"
DATA_FILE = DATA_DIR / "household.jsonl"
META_FILE = DATA_DIR / "household.json"

N_OBJECTS = 98
N_INSTANCES = 1457
MIN_INSTANCES = 8           # every object has at least this many situated instances
JITTER = 0.15               # sd of the seeded logit noise on every table
MISFIT = 9.0                # logit penalty of a location that does not fit room / activity / class
BASE_PRESENT = -3.5         # logit of a multi-valued value before its affinity is added
SPURIOUS = -4.5             # logit of a multi-valued value with no affinity (rare, label noise)

ACTIVITIES = ("stored", "in_use", "being_washed", "drying", "waiting_dirty", "chilled", "packed")
CONTAINERS = ("bottle", "bowl", "box", "can", "cup", "pan")
OBJECT_ROLES = ("class", "material", "transparency", "dimension", "physical_property", "shape",
                "price", "weight", "size", "color")
INSTANCE_ROLES = ("temperature", "fullness", "dampness", "cleanliness", "room", "location")
MULTI_ROLES = ("color", "dimension", "physical_property", "shape")
READING_ROLES = ("price", "weight", "size")

# ---- hand-written affinities ----------------------------------------------------------------------
_MATERIALS = {  # P(material | class), before jitter
    "bottle": {"plastic": .5, "glass": .35, "metal": .15},
    "bowl": {"ceramic": .4, "porcelain": .25, "glass": .15, "plastic": .15, "wood": .05},
    "box": {"paper": .5, "plastic": .3, "wood": .15, "metal": .05},
    "brush": {"plastic": .6, "wood": .35, "metal": .05},
    "can": {"metal": .9, "plastic": .1},
    "cup": {"ceramic": .35, "porcelain": .2, "glass": .2, "plastic": .15, "paper": .1},
    "fork": {"metal": .7, "plastic": .2, "wood": .1},
    "ladle": {"metal": .55, "plastic": .25, "wood": .2},
    "pan": {"metal": .85, "ceramic": .15},
    "spatula": {"plastic": .45, "metal": .3, "wood": .25},
    "sponge": {"foam": .85, "plastic": .15},
}
_TRANSPARENCY = {  # logits over (opaque, translucent, transparent) by material
    "glass": (-1, .5, 2.5), "plastic": (1, .3, 0), "paper": (2.5, 0, -3), "foam": (2.5, 0, -4),
    "metal": (5, -2, -5), "wood": (5, -2, -5), "ceramic": (4, -1, -5), "porcelain": (3, .5, -4),
}
_COLOR_BY_MATERIAL = {
    "metal": {"silver": 4, "black": 2, "gold": 1, "bronze": 1},
    "glass": {"clear": 4.5, "blue": .5, "green": .5},
    "wood": {"brown": 4},
    "ceramic": {"white": 3, "colorful": 1.5, "blue": 1, "black": 1, "red": .5, "green": .5},
    "porcelain": {"white": 4, "colorful": 1, "blue": 1, "gold": .5},
    "plastic": {"red": 1.5, "blue": 1.5, "green": 1.5, "yellow": 1.5, "pink": 1, "purple": 1,
                "orange": 1, "black": 1.5, "white": 1.5, "colorful": 1, "clear": 1},
    "paper": {"white": 2.5, "brown": 2.5, "colorful": 1.5},
    "foam": {"yellow": 3, "green": 2, "blue": 1.5, "pink": 1, "orange": 1},
}
_COLOR_BY_CLASS = {
    "sponge": {"yellow": 1, "green": 1}, "pan": {"black": 1.5}, "can": {"colorful": 1, "silver": 1},
    "box": {"brown": 1.5}, "bottle": {"clear": .5, "green": .5}, "brush": {"black": .5},
}
_DIMENSION_BY_CLASS = {
    "bottle": {"narrow": 5, "deep": 4, "long": 4}, "bowl": {"wide": 5, "deep": 4, "shallow": 4},
    "box": {"wide": 4, "deep": 4, "big": 3}, "brush": {"long": 4, "thin": 4, "narrow": 4},
    "can": {"short": 4, "narrow": 4}, "cup": {"deep": 4, "narrow": 4, "short": 4},
    "fork": {"long": 5, "thin": 5, "narrow": 4}, "ladle": {"long": 5, "deep": 4},
    "pan": {"wide": 5, "shallow": 5, "thin": 4}, "spatula": {"long": 4, "thin": 5, "wide": 4},
    "sponge": {"thick": 5, "short": 4, "small": 3},
}
_DIMENSION_BY_SIZE = {  # by size bin
    "small": {"small": 3, "short": 1, "thin": 1, "big": -3, "wide": -1},
    "medium": {},
    "large": {"big": 3, "long": 1, "wide": 1, "thick": 1, "small": -3},
}
_PROPERTY_BY_MATERIAL = {
    "glass": {"fragile": 6, "hard": 6}, "ceramic": {"fragile": 6, "hard": 6.5},
    "porcelain": {"fragile": 7, "hard": 6}, "metal": {"hard": 8, "elastic": -1}, "wood": {"hard": 7},
    "plastic": {"hard": 5, "elastic": 4.5, "compressible": 3, "soft": 2},
    "paper": {"compressible": 6, "soft": 4, "absorbent": 4.5}, "foam": {"soft": 7, "compressible": 7,
                                                                       "absorbent": 5, "elastic": 5},
}
_PROPERTY_BY_CLASS = {"sponge": {"absorbent": 3}, "brush": {"soft": 1, "elastic": 1},
                      "bottle": {"compressible": 1}, "box": {"compressible": .5}}
_SHAPE_BY_CLASS = {
    "bottle": {"hollow": 7.5, "curved": 4.5, "straight": 3.5}, "bowl": {"hollow": 5.5, "curved": 7.5},
    "box": {"angular": 7.5, "hollow": 5, "flat": 3.5}, "brush": {"straight": 5.5, "irregular": 4.5},
    "can": {"hollow": 6.5, "curved": 4.5, "straight": 4.5}, "cup": {"hollow": 7, "curved": 5.5},
    "fork": {"forked": 8.5, "sharp": 5.5, "straight": 5}, "ladle": {"curved": 6.5, "hollow": 5, "blunt": 4.5},
    "pan": {"flat": 6.5, "hollow": 3.5, "curved": 3.5}, "spatula": {"flat": 6.5, "blunt": 5.5, "straight": 4.5},
    "sponge": {"irregular": 4.5, "angular": 4.5, "flat": 4.5, "blunt": 4.5},
}
_PRICE = {"bottle": 8, "bowl": 9, "box": 5, "brush": 6, "can": 2, "cup": 8, "fork": 4, "ladle": 9,
          "pan": 25, "spatula": 7, "sponge": 2}
_PRICE_MAT = {"ceramic": 1.1, "foam": .8, "glass": 1.15, "metal": 1.15, "paper": .7, "plastic": .85,
              "porcelain": 1.35, "wood": 1.05}
_WEIGHT = {"bottle": .3, "bowl": .35, "box": .25, "brush": .1, "can": .4, "cup": .3, "fork": .05,
           "ladle": .15, "pan": 1.2, "spatula": .08, "sponge": .02}
_WEIGHT_MAT = {"ceramic": 1.4, "foam": .3, "glass": 1.4, "metal": 1.3, "paper": .4, "plastic": .5,
               "porcelain": 1.3, "wood": .9}
_SIDES = {"bottle": (.07, .07, .25), "bowl": (.16, .16, .07), "box": (.25, .2, .15), "brush": (.05, .04, .2),
          "can": (.07, .07, .11), "cup": (.08, .08, .1), "fork": (.025, .01, .19), "ladle": (.09, .05, .3),
          "pan": (.28, .28, .05), "spatula": (.07, .01, .3), "sponge": (.1, .07, .03)}
_WEIGHT_BY_SIZE = (.6, 1., 1.6)       # weight multiplier of a small / medium / large object
_READING_SD = {"price": .3, "weight": .3, "side": .2}

_ACTIVITY = {  # P(activity | class) in ACTIVITIES order
    "bottle": (.30, .25, .05, .05, .10, .15, .10), "bowl": (.35, .25, .10, .10, .15, .05, 0),
    "box": (.55, .15, 0, 0, .10, .05, .15), "brush": (.40, .30, .10, .10, .10, 0, 0),
    "can": (.40, .20, 0, 0, .15, .15, .10), "cup": (.30, .30, .10, .10, .15, .05, 0),
    "fork": (.35, .25, .12, .10, .15, 0, .03), "ladle": (.45, .25, .10, .10, .10, 0, 0),
    "pan": (.40, .30, .10, .08, .12, 0, 0), "spatula": (.45, .25, .10, .10, .10, 0, 0),
    "sponge": (.20, .35, .10, .25, .10, 0, 0),
}
# logits of the mutable roles by activity (ACTIVITIES order) and class adjustments
_TEMPERATURE_A = ((-3, 2, -3), (-1.5, 1, 0), (-2, .5, .5), (-3, 2, -1), (-2.5, 2, -1.5), (2.5, -.5, -5), (0, 1.5, -2))
_TEMPERATURE_C = {"pan": (-1, 0, 1.5), "ladle": (-1, 0, 1), "spatula": (-1, 0, 1), "cup": (0, 0, .5),
                  "bowl": (0, 0, .3), "bottle": (.7, 0, -1), "can": (.7, 0, -1), "sponge": (0, .5, -1),
                  "brush": (0, .5, -1), "box": (0, .5, -1)}
_FULLNESS_A = ((2, -1, 0), (-1.5, 1.2, 1.2), (3, -1, -3), (4, -2, -4), (1.5, 1, -2), (-2, .5, 2), (-2, .3, 2))
_FULLNESS_C = {"can": (-1, -1, 2), "box": (0, 0, 1), "bottle": (0, .5, .8), "pan": (1, 0, -1)}
_DAMPNESS_A = ((3.5, 0, -2), (1.5, 0, 0), (-3, .5, 3), (-2, 2, .5), (.5, 1, .5), (.5, 1.2, -.5), (2, 0, -1))
_DAMPNESS_C = {"sponge": (-1.5, 1, 1), "brush": (-.3, .3, 0)}
_CLEANLINESS_A = ((1.5, 1, -2.5), (0, 1, -.5), (-1, .5, 1.5), (2, .5, -3), (-3, 0, 2.5), (.5, 1.5, -1.5), (.5, 1, -1))
_CLEANLINESS_C = {"sponge": (-1, .5, .8), "brush": (-1, .5, .8)}
_HOME_ROOMS = {  # u[class, room] = 1 for these rooms, 0 otherwise
    "bottle": "kitchen dining_room living_room bedroom study garage balcony",
    "bowl": "kitchen dining_room living_room childs_room", "box": "closet garage study bedroom living_room kitchen",
    "brush": "bathroom laundry garage kitchen", "can": "kitchen garage balcony",
    "cup": "kitchen dining_room living_room study bedroom", "fork": "kitchen dining_room", "ladle": "kitchen",
    "pan": "kitchen", "spatula": "kitchen", "sponge": "kitchen bathroom laundry",
}
_G = {"DISH": "bowl cup", "UTENS": "fork ladle spatula", "KITCH": "bowl cup fork ladle pan spatula",
      "ALL": "bottle bowl box brush can cup fork ladle pan spatula sponge"}
# location: (rooms, activities, classes); group names above expand
_LOCATIONS = {
    "in_cabinet": ("kitchen dining_room garage", "stored", "ALL"),
    "in_upper_cabinet": ("kitchen", "stored", "bowl cup bottle can"),
    "in_lower_cabinet": ("kitchen", "stored", "pan bowl box bottle"),
    "in_pot_drawer": ("kitchen", "stored", "pan"),
    "in_utensil_drawer": ("kitchen", "stored", "UTENS"),
    "in_utensil_holder": ("kitchen", "stored in_use", "ladle spatula fork"),
    "in_drawer": ("kitchen bedroom study", "stored", "fork box brush"),
    "in_pantry": ("kitchen", "stored", "can box bottle bowl"),
    "in_china_cabinet": ("dining_room", "stored", "bowl cup"),
    "on_shelf": ("kitchen living_room bedroom garage", "stored", "ALL"),
    "on_counter": ("kitchen", "in_use waiting_dirty stored", "ALL"),
    "on_kitchen_island": ("kitchen", "in_use waiting_dirty", "KITCH bottle can"),
    "on_stove": ("kitchen", "in_use", "pan ladle spatula"),
    "on_stovetop": ("kitchen", "in_use waiting_dirty", "pan"),
    "in_oven": ("kitchen", "in_use stored", "pan bowl"),
    "in_microwave": ("kitchen", "in_use", "bowl cup"),
    "on_cutting_board": ("kitchen", "in_use", "fork spatula"),
    "in_sink": ("kitchen", "being_washed waiting_dirty", "KITCH sponge brush bottle"),
    "in_dishwasher": ("kitchen", "being_washed waiting_dirty", "KITCH bottle"),
    "on_dish_rack": ("kitchen", "drying", "KITCH"),
    "in_dish_drainer": ("kitchen", "drying", "KITCH"),
    "on_drying_mat": ("kitchen", "drying", "KITCH bottle"),
    "in_sink_cabinet": ("kitchen", "stored", "sponge brush bottle"),
    "in_fridge": ("kitchen", "chilled", "bottle can bowl cup box"),
    "in_freezer": ("kitchen garage", "chilled", "box bowl"),
    "on_fridge_top": ("kitchen", "stored", "box bottle"),
    "in_bread_box": ("kitchen", "stored", "box"),
    "in_trash_can": ("kitchen bathroom study bedroom", "waiting_dirty", "can box bottle sponge"),
    "in_recycling_bin": ("kitchen garage", "waiting_dirty", "can bottle box"),
    "on_spice_rack": ("kitchen", "stored", "bottle can"),
    "in_lunchbox": ("kitchen childs_room", "packed", "fork bottle box can"),
    "on_dining_table": ("dining_room kitchen", "in_use waiting_dirty", "DISH fork bottle can"),
    "on_sideboard": ("dining_room", "stored in_use", "bowl cup bottle"),
    "on_tray": ("dining_room living_room bedroom", "in_use waiting_dirty", "DISH fork bottle can"),
    "on_coffee_table": ("living_room", "in_use waiting_dirty", "cup bowl bottle can box"),
    "on_tv_stand": ("living_room", "stored", "box"),
    "on_sofa": ("living_room", "waiting_dirty in_use", "cup bowl bottle"),
    "on_mantel": ("living_room", "stored", "box cup"),
    "on_bookshelf": ("living_room study", "stored", "box cup"),
    "on_windowsill": ("living_room kitchen", "drying stored", "cup bottle sponge"),
    "on_desk": ("study bedroom", "in_use waiting_dirty", "cup bottle can box"),
    "in_desk_drawer": ("study", "stored", "box brush"),
    "in_pencil_cup": ("study", "stored", "brush"),
    "on_study_shelf": ("study", "stored", "box cup"),
    "in_filing_cabinet": ("study", "stored", "box"),
    "on_nightstand": ("bedroom", "in_use waiting_dirty", "cup bottle"),
    "in_nightstand_drawer": ("bedroom", "stored", "box brush"),
    "on_dresser": ("bedroom", "stored", "box brush"),
    "in_backpack": ("bedroom childs_room", "packed", "bottle box can fork"),
    "in_bag": ("bedroom closet living_room", "packed", "bottle box can brush"),
    "under_bed": ("bedroom childs_room", "stored", "box"),
    "on_bed": ("bedroom", "in_use", "box cup"),
    "in_toy_box": ("childs_room", "stored", "box bowl cup spatula"),
    "on_toy_shelf": ("childs_room", "stored", "box cup bowl"),
    "in_play_kitchen": ("childs_room", "in_use stored", "pan bowl cup spatula ladle fork"),
    "on_craft_table": ("childs_room", "in_use", "brush cup box"),
    "on_high_chair": ("childs_room dining_room", "in_use waiting_dirty", "bowl cup fork"),
    "in_bathroom_cabinet": ("bathroom", "stored", "brush bottle sponge box"),
    "on_bathroom_counter": ("bathroom", "in_use", "brush cup bottle"),
    "on_vanity": ("bathroom", "stored", "brush cup bottle"),
    "in_shower": ("bathroom", "in_use drying", "sponge brush bottle"),
    "on_shower_shelf": ("bathroom", "stored drying", "sponge bottle brush"),
    "in_bathtub": ("bathroom", "being_washed in_use", "sponge brush"),
    "on_bathtub": ("bathroom", "drying stored", "sponge brush bottle"),
    "on_towel_rack": ("bathroom", "drying", "sponge"),
    "on_toilet_tank": ("bathroom", "stored", "brush bottle box"),
    "in_laundry_sink": ("laundry", "being_washed waiting_dirty", "brush sponge bowl"),
    "on_laundry_shelf": ("laundry", "stored", "bottle box brush sponge"),
    "in_washing_machine": ("laundry", "being_washed", "sponge"),
    "on_washing_machine": ("laundry", "stored drying", "bottle box brush sponge"),
    "on_dryer": ("laundry", "drying stored", "sponge bottle brush"),
    "in_laundry_basket": ("laundry bedroom", "waiting_dirty", "sponge"),
    "in_utility_closet": ("laundry closet", "stored", "brush sponge bottle box"),
    "on_hook": ("laundry garage kitchen", "stored drying", "brush ladle spatula pan"),
    "on_closet_shelf": ("closet", "stored", "box bottle brush"),
    "in_storage_bin": ("closet garage", "stored", "box can bottle brush"),
    "in_wardrobe": ("closet bedroom", "stored", "box"),
    "in_shoe_cabinet": ("closet", "stored", "brush box"),
    "on_garage_shelf": ("garage", "stored", "can box bottle brush sponge"),
    "on_workbench": ("garage", "in_use waiting_dirty", "brush can box sponge"),
    "in_toolbox": ("garage", "stored", "brush"),
    "in_bucket": ("garage balcony laundry", "being_washed in_use", "sponge brush"),
    "on_pegboard": ("garage", "stored", "brush spatula"),
    "in_cooler": ("garage balcony", "chilled packed", "bottle can"),
    "in_crate": ("garage", "stored", "bottle can box"),
    "on_patio_table": ("balcony", "in_use waiting_dirty", "cup bowl bottle can fork"),
    "on_patio_chair": ("balcony", "in_use", "cup bottle"),
    "on_clothesline": ("balcony laundry", "drying", "sponge brush"),
    "on_grill": ("balcony", "in_use waiting_dirty", "pan spatula fork"),
    "in_planter": ("balcony", "stored", "can cup bowl"),
    "in_cooler_bag": ("balcony kitchen", "packed chilled", "bottle can box"),
}


# ---- helpers --------------------------------------------------------------------------------------
def _softmax(z: np.ndarray, axis: int = -1) -> np.ndarray:
    z = z - z.max(axis=axis, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=axis, keepdims=True)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-z))


def _vector(values: Sequence[str], weights: dict[str, float], default: float = 0.0) -> np.ndarray:
    """An array over ``values`` with ``weights[name]`` where given, ``default`` elsewhere."""
    unknown = set(weights) - set(values)
    if unknown:
        raise ValueError(f"affinity names not in the role: {sorted(unknown)}")
    return np.array([weights.get(v, default) for v in values], dtype=np.float64)


def _expand(spec: str) -> set[str]:
    out: set[str] = set()
    for word in spec.split():
        out.update(_G[word].split() if word in _G else [word])
    return out


def normal_cdf(x: np.ndarray) -> np.ndarray:
    """Standard normal CDF, elementwise (numpy has no erf; tables are small)."""
    x = np.asarray(x, dtype=np.float64)
    return np.vectorize(lambda t: 0.5 * (1.0 + math.erf(t / math.sqrt(2.0))))(x) if x.size else x


def percentile_edges(readings: np.ndarray, quantiles: Sequence[float] = (33.0, 66.0)) -> tuple[float, ...]:
    """LINK's bin edges: percentiles of the readings over all situated instances (numpy linear),
    rounded by ``portable_reading`` so that another CPU or numpy release writes the same numbers."""
    raw = np.percentile(np.asarray(readings, dtype=np.float64), list(quantiles))
    return tuple(portable_reading(e) for e in raw)


def bin_index(reading: float, edges: Sequence[float]) -> int:
    """LINK's rule with strict ``<``: below edge 0 -> bin 0, below edge 1 -> bin 1, else bin 2
    (compared at 12 significant digits, as ``Role.bin``)."""
    r = portable_reading(reading)
    for i, e in enumerate(edges):
        if r < portable_reading(e):
            return i
    return len(edges)


# ---- the network ----------------------------------------------------------------------------------
@dataclass
class ObjectDraw:
    """One physical object as drawn: class, material, transparency (indices), its multi-valued sets,
    its continuous readings and its size bin."""

    c: int
    m: int
    t: int
    sets: dict[str, list[int]]
    readings: dict[str, float]
    s: int = -1                 # size bin, known once the size edges are (see ``finish_object``)


@dataclass
class HouseholdWorld:
    """The network's parameters (deterministic from ``param_seed``) and how to sample from them.

    Array axes use the schema's value order within each role: ``p_material[c, m]``,
    ``p_location[c, r, a, l]`` and so on (see the module docstring for the graph).
    """

    param_seed: int = 0
    schema: Schema = field(default_factory=lambda: load_schema("link"))

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng([self.param_seed, 7919])
        s = self.schema
        self.values = {r.name: r.values for r in s.roles}
        self.classes = self.values["class"]
        self.nc = len(self.classes)
        self.container = np.array([c in CONTAINERS for c in self.classes])
        self._object_tables()
        self._instance_tables()
        del self._rng

    def _jitter(self, shape: tuple[int, ...]) -> np.ndarray:
        return self._rng.normal(0.0, JITTER, size=shape)

    def _bernoulli(self, affinity: np.ndarray) -> np.ndarray:
        """Presence probabilities of a multi-valued role: sigmoid(BASE_PRESENT + affinity + jitter)
        where an affinity is given, a rare SPURIOUS presence where it is zero."""
        logit = np.where(affinity == 0, SPURIOUS, BASE_PRESENT + affinity)
        return _sigmoid(logit + self._jitter(affinity.shape))

    def _table(self, logits: np.ndarray) -> np.ndarray:
        """Softmax over the last axis of jittered logits (where logits are finite)."""
        return _softmax(logits + self._jitter(logits.shape))

    # -- object level --
    def _object_tables(self) -> None:
        V, C = self.values, self.classes
        self.p_class = np.full(self.nc, 1.0 / self.nc)
        mat = np.array([_vector(V["material"], _MATERIALS[c]) for c in C])
        self.p_material = self._table(np.where(mat > 0, np.log(np.maximum(mat, 1e-12)), -np.inf))
        tr = np.array([_vector(V["transparency"], {}, 0) + np.array(_TRANSPARENCY[m]) for m in V["material"]])
        self.p_transparency = self._table(tr)
        # multi-valued: Bernoulli probabilities with parents on the leading axes
        col = (np.array([[_vector(V["color"], _COLOR_BY_MATERIAL[m]) for m in V["material"]] for _ in C])
               + np.array([_vector(V["color"], _COLOR_BY_CLASS.get(c, {})) for c in C])[:, None, :])
        self.p_color = self._bernoulli(col)                 # [c, m, v]
        dim = (np.array([_vector(V["dimension"], _DIMENSION_BY_CLASS[c]) for c in C])[:, None, :]
               + np.array([_vector(V["dimension"], _DIMENSION_BY_SIZE[b]) for b in V["size"]])[None])
        self.p_dimension = self._bernoulli(dim)             # [c, size bin, v]
        pp = (np.array([_vector(V["physical_property"], _PROPERTY_BY_MATERIAL[m]) for m in V["material"]])[None]
              + np.array([_vector(V["physical_property"], _PROPERTY_BY_CLASS.get(c, {})) for c in C])[:, None])
        self.p_physical_property = self._bernoulli(pp)       # [c, m, v]
        sh = np.array([_vector(V["shape"], _SHAPE_BY_CLASS[c]) for c in C])
        self.p_shape = self._bernoulli(sh)                   # [c, v]
        # readings: log-normal location parameters
        self.price_mu = (np.log([_PRICE[c] for c in C])[:, None]
                         + np.log([_PRICE_MAT[m] for m in V["material"]])[None, :])              # [c, m]
        self.weight_mu = (np.log([_WEIGHT[c] for c in C])[:, None, None]
                          + np.log([_WEIGHT_MAT[m] for m in V["material"]])[None, :, None]
                          + np.log(_WEIGHT_BY_SIZE)[None, None, :])                              # [c, m, size bin]
        self.side_mu = np.log([_SIDES[c] for c in C])                                            # [c, axis]

    # -- instance level --
    def _instance_tables(self) -> None:
        V, C = self.values, self.classes
        act = np.array([_ACTIVITY[c] for c in C])
        self.p_activity = self._table(np.where(act > 0, np.log(np.maximum(act, 1e-12)), -np.inf))
        nA = len(ACTIVITIES)
        self.p_temperature = self._by_activity(_TEMPERATURE_A, _TEMPERATURE_C, nA)
        self.p_fullness = self._by_activity(_FULLNESS_A, _FULLNESS_C, nA)
        self.p_fullness[~self.container] = 0.0           # non-containers lack the role
        self.p_dampness = self._by_activity(_DAMPNESS_A, _DAMPNESS_C, nA)
        self.p_cleanliness = self._by_activity(_CLEANLINESS_A, _CLEANLINESS_C, nA)
        self._room_location()

    def _by_activity(self, by_a: tuple, by_c: dict, n_act: int) -> np.ndarray:
        """[c, a, v] table: softmax(a-logit + class adjustment + jitter)."""
        la = np.array(by_a, dtype=np.float64)[None]
        lc = np.array([by_c.get(c, (0, 0, 0)) for c in self.classes], dtype=np.float64)[:, None]
        return self._table(np.broadcast_to(la + lc, (self.nc, n_act, la.shape[-1])).copy())

    def _room_location(self) -> None:
        V, C = self.values, self.classes
        rooms, locs = V["room"], V["location"]
        nR, nL, nA = len(rooms), len(locs), len(ACTIVITIES)
        fit_r = np.full((nR, nL), -MISFIT)
        fit_a = np.full((nA, nL), -MISFIT)
        fit_c = np.full((self.nc, nL), -MISFIT)
        used = np.zeros(nL, dtype=bool)
        for name, (rs, acts, cls) in _LOCATIONS.items():
            j = locs.index(name)
            used[j] = True
            for r in rs.split():
                fit_r[rooms.index(r), j] = 0.0
            for a in acts.split():
                fit_a[ACTIVITIES.index(a), j] = 0.0
            for c in _expand(cls):
                fit_c[C.index(c), j] = 0.0
        fit_r += np.where(fit_r == 0, self._jitter(fit_r.shape), 0.0)
        fit_a += np.where(fit_a == 0, self._jitter(fit_a.shape), 0.0)
        fit_c += np.where(fit_c == 0, self._jitter(fit_c.shape), 0.0)
        home = np.array([[1.0 if r in _HOME_ROOMS[c].split() else 0.0 for r in rooms] for c in C])
        home += self._jitter(home.shape)
        # joint logit over (room, location) given (class, activity): axes [c, a, r, l]
        z = (home[:, None, :, None] + fit_r[None, None] + fit_a[None, :, None, :] + fit_c[:, None, None, :])
        z = np.where(used, z, -np.inf)
        joint = np.exp(z - z.max(axis=(2, 3), keepdims=True))
        joint /= joint.sum(axis=(2, 3), keepdims=True)
        self.p_room = joint.sum(3)                                             # [c, a, r]
        cond = joint / np.maximum(self.p_room[..., None], 1e-300)              # [c, a, r, l]
        self.p_location = np.ascontiguousarray(cond.transpose(0, 2, 1, 3))     # [c, r, a, l]

    # ---- readings -> bins (the exact distribution of a bin for a new object) ----
    def reading_bins(self, role: str, edges: Sequence[float]) -> np.ndarray:
        """P(bin | parents) of a reading role under fixed ``edges``: [c, m, bin] for price,
        [c, m, size bin, bin] for weight, [c, bin] for size."""
        if role == "size":
            mu, sd = self.side_mu.sum(-1), _READING_SD["side"] * math.sqrt(3.0)
        else:
            mu, sd = getattr(self, f"{role}_mu"), _READING_SD[role]
        cdf = [normal_cdf((math.log(e) - mu) / sd) for e in edges]
        bounds = [np.zeros_like(mu), *cdf, np.ones_like(mu)]
        return np.stack([bounds[i + 1] - bounds[i] for i in range(len(edges) + 1)], axis=-1)

    # ---- sampling ----
    def sample_object(self, rng: np.random.Generator, c: int, size_edges: Sequence[float]) -> ObjectDraw:
        """Draw one new physical object of class ``c``; its size is binned by ``size_edges``."""
        return self.finish_object(rng, self.start_object(rng, c), size_edges)

    def start_object(self, rng: np.random.Generator, c: int) -> ObjectDraw:
        """Everything of an object that does not depend on its size bin."""
        m = int(rng.choice(len(self.p_material[c]), p=self.p_material[c]))
        t = int(rng.choice(3, p=self.p_transparency[m]))
        probs = {"color": self.p_color[c, m], "physical_property": self.p_physical_property[c, m],
                 "shape": self.p_shape[c]}
        sets = {role: _nonempty_bernoulli(rng, p) for role, p in probs.items()}
        readings = {
            "price": float(math.exp(rng.normal(self.price_mu[c, m], _READING_SD["price"]))),
            "size": float(np.prod(np.exp(rng.normal(self.side_mu[c], _READING_SD["side"])))),
        }
        return ObjectDraw(c, m, t, sets, readings)

    def finish_object(self, rng: np.random.Generator, obj: ObjectDraw, size_edges: Sequence[float]) -> ObjectDraw:
        """The size bin and what depends on it: the dimension set and the weight reading."""
        obj.s = bin_index(obj.readings["size"], size_edges)
        obj.sets["dimension"] = _nonempty_bernoulli(rng, self.p_dimension[obj.c, obj.s])
        obj.readings["weight"] = float(math.exp(rng.normal(self.weight_mu[obj.c, obj.m, obj.s],
                                                           _READING_SD["weight"])))
        return obj

    def sample_instance(self, rng: np.random.Generator, c: int) -> dict[str, int]:
        """Draw the instance-level values (indices within each role) of one situated instance."""
        a = int(rng.choice(len(ACTIVITIES), p=self.p_activity[c]))
        r = int(rng.choice(len(self.p_room[c, a]), p=self.p_room[c, a]))
        out = {"room": r, "location": int(rng.choice(self.p_location.shape[-1], p=self.p_location[c, r, a]))}
        for role in ("temperature", "fullness", "dampness", "cleanliness"):
            if role == "fullness" and not self.container[c]:
                continue
            p = getattr(self, f"p_{role}")[c, a]
            out[role] = int(rng.choice(len(p), p=p))
        return out

    def pairs(self, obj: ObjectDraw, inst: dict[str, int], bins: dict[str, int]) -> list[tuple[str, str]]:
        """The (role, value) pairs of one situated instance, in schema role order."""
        V = self.values
        single = {"class": obj.c, "material": obj.m, "transparency": obj.t, **bins, **inst}
        out: list[tuple[str, str]] = []
        for role in self.schema.role_names:
            if role in obj.sets:
                out.extend((role, V[role][j]) for j in obj.sets[role])
            elif role in single:
                out.append((role, V[role][single[role]]))
        return out

    def draw(self, seed: int, n_objects: int = N_OBJECTS, n_instances: int = N_INSTANCES
             ) -> tuple[list[ObjectDraw], np.ndarray, list[list[dict[str, int]]]]:
        """Draw the objects (classes stratified: a shuffled round-robin over the classes), the number
        of situated instances of each (``MIN_INSTANCES`` plus a multinomial share of the rest, so the
        total is exact), and the instance-level values of every instance."""
        rng = np.random.default_rng(seed)
        classes = rng.permutation(np.arange(n_objects) % self.nc)
        objects = [self.start_object(rng, int(c)) for c in classes]
        counts = MIN_INSTANCES + rng.multinomial(n_instances - MIN_INSTANCES * n_objects,
                                                 np.full(n_objects, 1.0 / n_objects))
        size_edges = self._edges("size", objects, counts)
        for o in objects:
            self.finish_object(rng, o, size_edges)
        instances = [[self.sample_instance(rng, o.c) for _ in range(k)] for o, k in zip(objects, counts)]
        return objects, counts, instances

    def bin_edges(self, objects: Sequence[ObjectDraw], counts: np.ndarray) -> dict[str, tuple[float, ...]]:
        """LINK's percentile edges of each reading role over all situated instances."""
        return {role: self._edges(role, objects, counts) for role in READING_ROLES}

    def _edges(self, role: str, objects: Sequence[ObjectDraw], counts: np.ndarray) -> tuple[float, ...]:
        bins = self.schema.role(role).bins
        return percentile_edges(np.repeat([o.readings[role] for o in objects], counts),
                                bins.quantiles if bins else (33.0, 66.0))

    def sample(self, seed: int, n_objects: int = N_OBJECTS, n_instances: int = N_INSTANCES
               ) -> tuple[list[Observation], dict]:
        """Draw a world and bin its readings; returns the observations and metadata (counts and the
        percentile bin edges used)."""
        objects, counts, instances = self.draw(seed, n_objects, n_instances)
        edges = self.bin_edges(objects, counts)
        observations, iid = [], 0
        for oid, (obj, insts) in enumerate(zip(objects, instances)):
            bins = {role: bin_index(obj.readings[role], edges[role]) for role in READING_ROLES}
            for inst in insts:
                observations.append(Observation.make(self.pairs(obj, inst, bins), oid, iid))
                iid += 1
        per_class = np.bincount([o.c for o in objects], minlength=self.nc)
        meta = {"generator_version": GENERATOR_VERSION, "seed": seed, "param_seed": self.param_seed,
                "n_objects": n_objects, "n_instances": int(counts.sum()), "n_classes": self.nc,
                "bin_edges": {k: list(v) for k, v in edges.items()},
                "objects_per_class": {c: int(per_class[i]) for i, c in enumerate(self.classes)}}
        return observations, meta


def _nonempty_bernoulli(rng: np.random.Generator, p: np.ndarray) -> list[int]:
    """Indices present under independent Bernoullis ``p``, conditioned on at least one (rejection)."""
    while True:
        hit = np.flatnonzero(rng.random(len(p)) < p)
        if len(hit):
            return hit.tolist()


# ---- public API -----------------------------------------------------------------------------------
def generate(seed: int = 0) -> list[Observation]:
    """The household world drawn with ``seed`` (seed 0 is the shipped data)."""
    return HouseholdWorld().sample(seed)[0]


def load_observations() -> list[Observation]:
    """The shipped household world (``ontology/data/household.jsonl``)."""
    return read_jsonl(DATA_FILE)


def load_metadata() -> dict:
    """Seed, counts, bin edges and generator version of the shipped data."""
    return json.loads(META_FILE.read_text())


def write_world(seed: int, out: Path, meta_out: Path | None = None) -> dict:
    """Generate and write the JSONL (and its metadata JSON beside it); returns the metadata."""
    observations, meta = HouseholdWorld().sample(seed)
    write_jsonl(out, observations)
    meta["sha256"] = hashlib.sha256(Path(out).read_bytes()).hexdigest()
    meta_out = meta_out or Path(out).with_suffix(".json")
    meta_out.write_text(json.dumps(meta, indent=2) + "\n")
    return meta


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m linkkb.ontology.generators.household --seed 0 --out ontology/data/household.jsonl``."""
    ap = argparse.ArgumentParser(description="Generate the built-in household world.")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=DATA_FILE)
    ap.add_argument("--meta", type=Path, default=None, help="metadata JSON (default: OUT with .json)")
    args = ap.parse_args(argv)
    meta = write_world(args.seed, args.out, args.meta)
    edges = ", ".join(f"{k} {v[0]!r} {v[1]!r}" for k, v in meta["bin_edges"].items())
    print(f"wrote {meta['n_instances']} instances of {meta['n_objects']} objects to {args.out} (edges: {edges})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
