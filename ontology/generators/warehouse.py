"""The warehouse world: a second domain (items in zones and slots) with a known network, so its exact
posterior is the ceiling for any reasoner trained on its data.

Why: nothing in linkkb may depend on the household; a world of another domain, run through every
verb of the KB, shows it. The vocabulary is ``ontology/warehouse.ttl`` (which declares zone and slot
as its place roles); the network has the shape of the generated worlds of
:mod:`linkkb.ontology.generators.family` (hidden class C, subtype Z, situation state S; groups of
roles independent given a hub), so :class:`linkkb.reasoners.bayes_worlds.WorldPosterior` computes its
exact posterior unchanged. Its tables are set by hand where the domain says something (gas
cylinders are steel, pressurised and kept in the hazmat cage; arriving items are at receiving) and
drawn from the seed elsewhere:

- object hub (C, Z): ``weight`` is a child of ``material`` and ``size`` (an n-ary interaction: dense
  material and large size make heavy items), ``hazard`` a base role, ``color`` (label colours) a
  multi-valued role;
- situation hub (C, S), S one of arriving, stored, picked, shipping, quarantined: ``slot`` is a child
  of ``zone`` with ``P(slot | zone, S) = 0`` outside the zone's slots (a zone contains its slots, as
  the schema's ``lk:placeRoles ( lk:zone lk:slot )`` says); ``condition``, ``fill`` and
  ``temperature`` are base roles.

Reports are noisy and incomplete as in the generated worlds (label noise, roles missing at random).
``python -m linkkb.ontology.generators.warehouse`` writes ``ontology/data/warehouse.jsonl``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..histories import format_time, parse_time
from ..jsonl import read_jsonl, write_jsonl
from ..schema import Schema, load_schema
from ..types import Observation
from .family import Group, RoleSpec, World
from .family_shape import Shape
from .sampling import softmax

DATA_FILE = Path(__file__).resolve().parents[1] / "data" / "warehouse.jsonl"
META_FILE = DATA_FILE.with_suffix(".json")
START = parse_time("2027-01-04T08:00:00Z")

CLASSES = ("pallet", "carton", "tote", "drum", "crate", "sack", "cable_reel", "gas_cylinder")
STATES = ("arriving", "stored", "picked", "shipping", "quarantined")
MATERIALS = ("cardboard", "paper", "fabric", "plastic", "wood", "steel")
SIZES = ("small", "medium", "large", "oversize")
SLOTS = {
    "receiving": ("at_dock_door", "on_inbound_lane", "on_inspection_table"),
    "bulk_storage": ("on_high_rack", "on_low_rack", "on_floor_block"),
    "cold_store": ("in_freezer", "in_chiller", "on_cold_rack"),
    "hazmat_cage": ("in_flammables_cabinet", "in_gas_cage", "on_spill_pallet"),
    "picking": ("on_pick_shelf", "in_pick_bin", "on_mezzanine"),
    "dispatch": ("at_outbound_dock", "on_staging_lane", "on_wrapping_station"),
}
ZONES = tuple(SLOTS)

# Affinities (relative weights; unlisted values get FLOOR) of each class or state.
FLOOR = 0.03
MATERIAL = {"pallet": {"wood": 6, "plastic": 2, "steel": 1}, "carton": {"cardboard": 9, "paper": 1},
            "tote": {"plastic": 9}, "drum": {"steel": 5, "plastic": 4}, "crate": {"wood": 7, "plastic": 2},
            "sack": {"fabric": 6, "paper": 4}, "cable_reel": {"wood": 6, "steel": 3, "plastic": 1},
            "gas_cylinder": {"steel": 9}}
SIZE = {"pallet": {"large": 6, "oversize": 3}, "carton": {"small": 4, "medium": 5, "large": 2},
        "tote": {"small": 3, "medium": 6}, "drum": {"medium": 3, "large": 6},
        "crate": {"medium": 3, "large": 5, "oversize": 2}, "sack": {"small": 3, "medium": 5, "large": 2},
        "cable_reel": {"medium": 4, "large": 4, "oversize": 2}, "gas_cylinder": {"medium": 6, "large": 3}}
HAZARD = {"drum": {"non_hazardous": 3, "flammable": 4, "corrosive": 3},
          "gas_cylinder": {"pressurised": 9, "flammable": 2}}
SAFE = {"non_hazardous": 9, "flammable": 0.2}
COLOR = {"pallet": {"blue": 0.6, "green": 0.3}, "carton": {"white": 0.5, "red": 0.2},
         "tote": {"blue": 0.5, "green": 0.4, "yellow": 0.3}, "drum": {"blue": 0.6, "red": 0.3, "yellow": 0.3},
         "crate": {"orange": 0.4, "white": 0.3}, "sack": {"white": 0.6, "green": 0.2},
         "cable_reel": {"orange": 0.4, "red": 0.3}, "gas_cylinder": {"white": 0.6, "orange": 0.4, "green": 0.3}}
DENSITY = {"cardboard": 0.2, "paper": 0.25, "fabric": 0.35, "plastic": 0.4, "wood": 0.6, "steel": 1.0}
BULK = {"small": 0.2, "medium": 0.45, "large": 0.75, "oversize": 1.0}
STATE_P = {"arriving": 0.15, "stored": 0.45, "picked": 0.15, "shipping": 0.15, "quarantined": 0.10}
STATE_ZONE = {"arriving": {"receiving": 8}, "picked": {"picking": 6, "dispatch": 2},
              "shipping": {"dispatch": 8}, "quarantined": {"receiving": 3, "hazmat_cage": 3}}
STORE_ZONE = {"pallet": {"bulk_storage": 6}, "carton": {"bulk_storage": 3, "picking": 3, "cold_store": 1},
              "tote": {"picking": 6, "cold_store": 2}, "drum": {"hazmat_cage": 4, "bulk_storage": 3},
              "crate": {"bulk_storage": 6, "cold_store": 1}, "sack": {"bulk_storage": 4, "cold_store": 2},
              "cable_reel": {"bulk_storage": 6}, "gas_cylinder": {"hazmat_cage": 8}}
SLOT_NUDGE = {("arriving", "at_dock_door"): 1.5, ("quarantined", "on_inspection_table"): 2.5,
              ("shipping", "at_outbound_dock"): 1.5, ("picked", "in_pick_bin"): 1.0}
CONDITION = {"picked": {"intact": 6, "opened": 3}, "quarantined": {"intact": 2, "damaged": 5}}
FILL = {"arriving": {"full": 6}, "stored": {"full": 6, "partial": 1}, "picked": {"partial": 5, "empty": 1},
        "shipping": {"full": 5, "partial": 1}, "quarantined": {"partial": 2, "empty": 1, "full": 1}}
CHILLED = {"tote": {"chilled": 2, "frozen": 1}, "carton": {"chilled": 1, "frozen": 1}, "sack": {"chilled": 0.5}}

# (name, level, kind, values, label noise, missing rate), in the schema's role order
ROLES = (("class", "object", "class", CLASSES, 0.01, 0.01), ("material", "object", "parent", MATERIALS, 0.03, 0.05),
         ("size", "object", "parent", SIZES, 0.03, 0.05), ("weight", "object", "child", ("light", "medium", "heavy"),
                                                              0.03, 0.10),
         ("hazard", "object", "base", ("non_hazardous", "flammable", "corrosive", "pressurised"), 0.02, 0.10),
         ("color", "object", "multi", ("red", "blue", "green", "yellow", "white", "orange"), 0.0, 0.05),
         ("zone", "situation", "parent", ZONES, 0.02, 0.03),
         ("slot", "situation", "child", tuple(s for z in ZONES for s in SLOTS[z]), 0.02, 0.05),
         ("condition", "situation", "base", ("intact", "opened", "damaged"), 0.03, 0.10),
         ("fill", "situation", "base", ("empty", "partial", "full"), 0.03, 0.20),
         ("temperature", "situation", "base", ("ambient", "chilled", "frozen"), 0.02, 0.10))
SHAPE = Shape(n_classes=len(CLASSES), n_object_roles=5, n_situation_roles=5, n_subtypes=2, n_states=len(STATES),
              objects_per_class=12, instances_per_object=12, max_values=18, n_multi=1, n_interactions=2,
              noise=0.02, missing=0.08)


def weights(row: Mapping[str, float], values: Sequence[str]) -> np.ndarray:
    """Weights over ``values``: the listed affinities, FLOOR elsewhere."""
    out = np.full(len(values), FLOOR)
    for v, a in row.items():
        out[list(values).index(v)] = a
    return out


def affinity(rows: Sequence[str], table: Mapping[str, Mapping[str, float]], values: Sequence[str],
             default: Mapping[str, float] | None = None) -> np.ndarray:
    """``[rows, values]``: each row's affinities (``default`` for a row the table does not list)."""
    return np.stack([weights(table.get(r, default or {}), values) for r in rows])


@dataclass
class WarehouseWorld(World):
    """The warehouse network (tables from ``seed``; the shipped data uses seed 0)."""

    def __post_init__(self) -> None:
        rng = np.random.default_rng([self.seed, 0x3A4E])
        self.roles = [RoleSpec(n, lvl, len(vs), kind, noise, miss, values=vs) for n, lvl, kind, vs, noise, miss in ROLES]
        groups = [Group("object", (0,), "class"), Group("object", (1, 2, 3), "sparse"), Group("object", (4,), "base"),
                  Group("object", (5,), "multi"), Group("situation", (6, 7), "sparse"),
                  Group("situation", (8,), "base"), Group("situation", (9,), "base"), Group("situation", (10,), "base")]
        self.groups = []
        for g in groups:
            self._attach(g)
        self._warehouse_tables(rng)

    def _warehouse_tables(self, rng: np.random.Generator) -> None:
        nc, nz, ns = len(CLASSES), SHAPE.n_subtypes, len(STATES)
        vals = [r.values for r in self.roles]

        def draw(base: np.ndarray, hub: tuple[int, int], sd: float) -> np.ndarray:
            """softmax(log base + noise) over the last axis, base broadcast to ``hub + (k,)``."""
            return softmax(np.log(np.broadcast_to(base, hub + base.shape[-1:])) + rng.normal(0, sd, hub + base.shape[-1:]))

        self.p_c = np.full(nc, 1.0 / nc)
        self.p_z = softmax(rng.normal(0, 0.7, (nc, nz)))
        self.p_s = draw(np.array([STATE_P[s] for s in STATES]), (nc, nz), 0.3)
        t: dict[int, np.ndarray] = {}
        t[1] = draw(affinity(CLASSES, MATERIAL, vals[1])[:, None, :], (nc, nz), 0.5)
        t[2] = draw(affinity(CLASSES, SIZE, vals[2])[:, None, :], (nc, nz), 0.5)
        mass = np.array([[DENSITY[m] * BULK[s] for s in SIZES] for m in MATERIALS]) * 2.0   # [material, size]
        heavy = -4.0 * (mass[..., None] - np.arange(3)) ** 2                                  # [m, s, weight]
        t[3] = softmax(heavy[None] + rng.normal(0, 0.1, (nc,) + heavy.shape))
        t[4] = draw(affinity(CLASSES, HAZARD, vals[4], SAFE)[:, None, :], (nc, nz), 0.3)
        p = affinity(CLASSES, COLOR, vals[5])[:, None, :]
        t[5] = 1.0 / (1.0 + np.exp(-(np.log(p / (1 - p)) + rng.normal(0, 0.4, (nc, nz, len(vals[5]))))))
        base = np.array([[weights(STORE_ZONE[c] if s == "stored" else STATE_ZONE[s], ZONES)
                          + 0.3 * weights(STORE_ZONE[c], ZONES) for s in STATES] for c in CLASSES])
        t[6] = draw(base, (nc, ns), 0.3)
        t[7] = self._slot_table(rng, ns)
        t[8] = draw(affinity(STATES, CONDITION, vals[8], {"intact": 9, "opened": 0.5})[None], (nc, ns), 0.3)
        t[9] = draw(affinity(STATES, FILL, vals[9])[None], (nc, ns), 0.3)
        t[10] = draw(affinity(CLASSES, CHILLED, vals[10], {})[:, None, :] + np.array([6.0, 0, 0]), (nc, ns), 0.3)
        self.table = t

    def _slot_table(self, rng: np.random.Generator, ns: int) -> np.ndarray:
        """``[state, zone, 1, slot]``: P(slot | zone, state), zero outside the zone's own slots."""
        slots = self.roles[7].values
        out = np.zeros((ns, len(ZONES), 1, len(slots)))
        for s, state in enumerate(STATES):
            for z, zone in enumerate(ZONES):
                idx = [slots.index(x) for x in SLOTS[zone]]
                logits = rng.normal(0, 0.8, len(idx)) + [SLOT_NUDGE.get((state, x), 0.0) for x in SLOTS[zone]]
                out[s, z, 0, idx] = softmax(np.asarray(logits))
        return out

    @cached_property
    def observations(self) -> list[Observation]:
        """The world's observations, each object's sightings an hour apart (objects start a minute
        apart from 2027-01-04T08:00Z), so the KB's object memory has histories to read. The times are
        not evidence: sightings of one object are independent given its class, subtype and state."""
        out = []
        for o in self.sample(np.random.default_rng([self.seed, 0xDA7A])):     # the generated worlds' draw
            j = int(o.instance_id.rsplit("-", 1)[1])
            t = START + 60 * int(o.object_id) + 3600 * j
            out.append(replace(o, time=format_time(float(t))))
        return out

    # ---- identity ---------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return "warehouse" if self.seed == 0 else f"warehouse-{self.seed}"

    @property
    def spec(self) -> dict:
        return {"seed": self.seed}

    @cached_property
    def schema(self) -> Schema:
        """The shipped warehouse schema (``ontology/warehouse.ttl``), checked against the network."""
        s = load_schema("warehouse")
        mine = [(r.name, tuple(r.values)) for r in self.roles]
        if [(r.name, r.values) for r in s.roles] != mine:
            raise ValueError("ontology/warehouse.ttl and the warehouse network disagree on roles or values")
        return s


def warehouse_world(seed: int = 0) -> WarehouseWorld:
    return WarehouseWorld(int(seed), SHAPE)


def load_observations() -> list[Observation]:
    """The shipped warehouse observations (``ontology/data/warehouse.jsonl``, seed 0)."""
    return read_jsonl(DATA_FILE)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m linkkb.ontology.generators.warehouse [--seed 0] [--out FILE]``: write the data."""
    ap = argparse.ArgumentParser(description="Generate the warehouse world's observations.")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=DATA_FILE)
    args = ap.parse_args(argv)
    world = warehouse_world(args.seed)
    write_jsonl(args.out, world.observations)
    meta = {"seed": args.seed, "n_objects": len({o.object_id for o in world.observations}),
            "n_instances": len(world.observations),
            "sha256": hashlib.sha256(args.out.read_bytes()).hexdigest()}
    args.out.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n")
    print(f"wrote {args.out}: {meta['n_instances']} observations of {meta['n_objects']} objects")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
