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
additive logit built from hand-written affinities (``MATERIALS``, ``COLOR_BY_MATERIAL``, ...; a
multi-valued value without any affinity is present only rarely, logit ``SPURIOUS``), plus a seeded
Gaussian jitter (``param_seed``, sd ``JITTER``) so that no table is exactly hand-tidy. The factors
are low-rank on purpose (a few main effects per child, no free table over all parent combinations)
so that a reasoner can learn them from about a thousand instances of about seventy objects.

Location is the n-ary part. Each location lists the rooms it is in, the activities it serves and the
classes it takes (``LOCATIONS``); ``logit(room, location | C, A) = u[C, room] + fit_room + fit_act +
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
from .household_tables import (ACTIVITY, CLASS_GROUPS, CLEANLINESS_A, CLEANLINESS_C, COLOR_BY_CLASS,
                               COLOR_BY_MATERIAL, DAMPNESS_A, DAMPNESS_C, DIMENSION_BY_CLASS,
                               DIMENSION_BY_SIZE, FULLNESS_A, FULLNESS_C, HOME_ROOMS, LOCATIONS, MATERIALS,
                               PRICE, PRICE_MAT, PROPERTY_BY_CLASS, PROPERTY_BY_MATERIAL, READING_SD,
                               SHAPE_BY_CLASS, SIDES, TEMPERATURE_A, TEMPERATURE_C, TRANSPARENCY, WEIGHT,
                               WEIGHT_BY_SIZE, WEIGHT_MAT)
from .sampling import nonempty_bernoulli, sigmoid, softmax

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

# ---- helpers --------------------------------------------------------------------------------------
def _vector(values: Sequence[str], weights: dict[str, float], default: float = 0.0) -> np.ndarray:
    """An array over ``values`` with ``weights[name]`` where given, ``default`` elsewhere."""
    unknown = set(weights) - set(values)
    if unknown:
        raise ValueError(f"affinity names not in the role: {sorted(unknown)}")
    return np.array([weights.get(v, default) for v in values], dtype=np.float64)


def _expand(spec: str) -> set[str]:
    out: set[str] = set()
    for word in spec.split():
        out.update(CLASS_GROUPS[word].split() if word in CLASS_GROUPS else [word])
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
        return sigmoid(logit + self._jitter(affinity.shape))

    def _table(self, logits: np.ndarray) -> np.ndarray:
        """Softmax over the last axis of jittered logits (where logits are finite)."""
        return softmax(logits + self._jitter(logits.shape))

    # -- object level --
    def _object_tables(self) -> None:
        V, C = self.values, self.classes
        self.p_class = np.full(self.nc, 1.0 / self.nc)
        mat = np.array([_vector(V["material"], MATERIALS[c]) for c in C])
        self.p_material = self._table(np.where(mat > 0, np.log(np.maximum(mat, 1e-12)), -np.inf))
        tr = np.array([_vector(V["transparency"], {}, 0) + np.array(TRANSPARENCY[m]) for m in V["material"]])
        self.p_transparency = self._table(tr)
        # multi-valued: Bernoulli probabilities with parents on the leading axes
        col = (np.array([[_vector(V["color"], COLOR_BY_MATERIAL[m]) for m in V["material"]] for _ in C])
               + np.array([_vector(V["color"], COLOR_BY_CLASS.get(c, {})) for c in C])[:, None, :])
        self.p_color = self._bernoulli(col)                 # [c, m, v]
        dim = (np.array([_vector(V["dimension"], DIMENSION_BY_CLASS[c]) for c in C])[:, None, :]
               + np.array([_vector(V["dimension"], DIMENSION_BY_SIZE[b]) for b in V["size"]])[None])
        self.p_dimension = self._bernoulli(dim)             # [c, size bin, v]
        pp = (np.array([_vector(V["physical_property"], PROPERTY_BY_MATERIAL[m]) for m in V["material"]])[None]
              + np.array([_vector(V["physical_property"], PROPERTY_BY_CLASS.get(c, {})) for c in C])[:, None])
        self.p_physical_property = self._bernoulli(pp)       # [c, m, v]
        sh = np.array([_vector(V["shape"], SHAPE_BY_CLASS[c]) for c in C])
        self.p_shape = self._bernoulli(sh)                   # [c, v]
        # readings: log-normal location parameters
        self.price_mu = (np.log([PRICE[c] for c in C])[:, None]
                         + np.log([PRICE_MAT[m] for m in V["material"]])[None, :])              # [c, m]
        self.weight_mu = (np.log([WEIGHT[c] for c in C])[:, None, None]
                          + np.log([WEIGHT_MAT[m] for m in V["material"]])[None, :, None]
                          + np.log(WEIGHT_BY_SIZE)[None, None, :])                              # [c, m, size bin]
        self.side_mu = np.log([SIDES[c] for c in C])                                            # [c, axis]

    # -- instance level --
    def _instance_tables(self) -> None:
        V, C = self.values, self.classes
        act = np.array([ACTIVITY[c] for c in C])
        self.p_activity = self._table(np.where(act > 0, np.log(np.maximum(act, 1e-12)), -np.inf))
        nA = len(ACTIVITIES)
        self.p_temperature = self._by_activity(TEMPERATURE_A, TEMPERATURE_C, nA)
        self.p_fullness = self._by_activity(FULLNESS_A, FULLNESS_C, nA)
        self.p_fullness[~self.container] = 0.0           # non-containers lack the role
        self.p_dampness = self._by_activity(DAMPNESS_A, DAMPNESS_C, nA)
        self.p_cleanliness = self._by_activity(CLEANLINESS_A, CLEANLINESS_C, nA)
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
        for name, (rs, acts, cls) in LOCATIONS.items():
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
        home = np.array([[1.0 if r in HOME_ROOMS[c].split() else 0.0 for r in rooms] for c in C])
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
            mu, sd = self.side_mu.sum(-1), READING_SD["side"] * math.sqrt(3.0)
        else:
            mu, sd = getattr(self, f"{role}_mu"), READING_SD[role]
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
        sets = {role: nonempty_bernoulli(rng, p) for role, p in probs.items()}
        readings = {
            "price": float(math.exp(rng.normal(self.price_mu[c, m], READING_SD["price"]))),
            "size": float(np.prod(np.exp(rng.normal(self.side_mu[c], READING_SD["side"])))),
        }
        return ObjectDraw(c, m, t, sets, readings)

    def finish_object(self, rng: np.random.Generator, obj: ObjectDraw, size_edges: Sequence[float]) -> ObjectDraw:
        """The size bin and what depends on it: the dimension set and the weight reading."""
        obj.s = bin_index(obj.readings["size"], size_edges)
        obj.sets["dimension"] = nonempty_bernoulli(rng, self.p_dimension[obj.c, obj.s])
        obj.readings["weight"] = float(math.exp(rng.normal(self.weight_mu[obj.c, obj.m, obj.s],
                                                           READING_SD["weight"])))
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
