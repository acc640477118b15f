"""A family of random worlds: seeded Bayesian networks with an exact posterior, for honest evaluation.

Why: the built-in household world (``world.py``) is one hand-made world; defaults tuned on it need
not carry over. A generated world has a vocabulary, shape and tables nobody chose, and because its
network is known, the exact posterior (the ``bayes`` reasoner) is the best any reasoner can do on it.
``family("dev")`` (seeds 0-9) is for choosing defaults; ``family("test")`` (seeds 100-119, shapes
drawn the same way) is for quoting figures and must never be looked at while choosing anything.

Usage::

    from linkkb.ontology.generators.family import family, generate_world
    for world in family("dev"):
        train, valid, test = world.split(seed=0)        # object-level 70/15/15 Datasets
        ...fit on train, score on test, compare with Bayes(world.schema)...
    w = generate_world(7, n_classes=5)                   # any shape parameter may be fixed

The network
-----------
Three hidden variables, the only latent ones:

- ``C`` the object's class, uniform; the role ``class`` is a (noisy) report of it.
- ``Z`` the object's subtype, ``P(Z | C)`` (1-4 subtypes a class; "the cheap plastic kind of cup").
- ``S`` the situation state of one situated instance, ``P(S | C, Z)`` (1-6 states, like the
  household world's activity: stored, in use, being washed...).

Every other variable is a role. Object-level roles are drawn once per physical object from the
object hub ``(C, Z)``; situation-level roles afresh for every situated instance from the situation hub
``(C, S)`` (the subtype reaches a situation only through ``S``). Given its hub, each role belongs to
exactly one *group*, and groups are independent given the hub:

- a **base** role: ``P(x | hub)``, a softmax of sparse affinities (each class / subtype / state
  favours a few values strongly) plus Gaussian noise on every logit;
- a **multi-valued** role: independent Bernoullis ``p(v present | hub)`` (sparse affinities, rare
  spurious values), conditioned on at least one value present (the LINK color construction);
- an **interaction** group: one or two base *parent* roles and a *child* role with
  ``P(child | x1, x2, h)``, where ``h`` is the hub's class (object level) or state (situation level).
  Kind ``sparse``: main effects of each parent plus a sparse joint term per parent combination;
  kind ``xor``: the child is (with high probability) ``(a[x1] + b[x2] (+ g[h])) mod K``, with
  near-uniform parents, so that every pairwise marginal is nearly flat and no pairwise model can learn
  it; ``(+ g[h])`` makes it a three-way interaction with the class or state.

What a robot writes down is a noisy, incomplete report of the true values: every single-valued role
is reported through a **label-noise** channel (the true value with probability ``1 - eps``, else a
uniform value of the role, fresh for each situated instance), and every role is **missing** from an
observation independently with probability ``m_role`` (missing completely at random, so a missing
role is simply not evidence).

Exact inference (how ``bayes`` stays cheap)
--------------------------------------------
A query is about one situated instance of a NEW object (as in an object-level test split). For each
group ``g`` the evidence likelihood ``L_g(hub)`` sums over the group's unobserved true values: one
row lookup for a base role, a product of presence probabilities over the known values for a
multi-valued role, and for an interaction group ``sum_{x1,x2} P(x1|h) e1(x1) P(x2|h) e2(x2)
P(obs child | x1, x2, h)`` with ``e`` the noise channel's column of the reported parent value (ones
when missing), at most 6 x 6 terms. Then

``P(target, knowns) = sum_{c,z} P(c) P(z|c) prod_{object g} L_g(c,z) sum_s P(s|c,z) prod_{situation g} L_g(c,s)``

with the target's group replaced by its table over the target's values. Hubs have at most 160
(object) and 240 (situation) states, so a query costs a few hundred thousand flops. The class, the
subtype and the state of a novel object are integrated out exactly. ``linkkb.reasoners.bayes``
implements it; ``tests/test_worlds.py`` checks it against brute-force enumeration of the joint.

Multi-valued targets follow the household reasoner's reading: the answer ranks a value ``v`` by
``P(v present, known values present, other evidence)``, normalised over the candidates.

Files: :meth:`World.observations` are plain :class:`Observation` objects; ``linkkb.world_files``
(KB layer) writes them as JSONL, the raw LINK pickle (raw role names: ``purity``,
``specific_place``, ``spatial_distribution``) and RDF, with the world's schema beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, Sequence

import numpy as np

from ..domain import Domain
from ..schema import Role, Schema
from ..types import Observation
from .family_shape import Shape, draw_shape
from .sampling import (DEV_SEEDS, TEST_SEEDS, GeneratedWorld, check_shape, nonempty_bernoulli, parse_world_name,
                       sigmoid, softmax, sparse_logits)
from .sampling import world_seeds as family_seeds

GENERATOR_VERSION = "1.0"

# Role names: LINK's first (they have raw names in the LINK pickle), then others.
OBJECT_ROLE_NAMES = ("material", "color", "transparency", "dimension", "physical_property", "shape",
                     "finish", "pattern", "texture", "brand", "grip", "origin", "style", "handle",
                     "coating", "edge", "lid", "base", "seal", "mount", "weave", "trim", "rim")
SITUATION_ROLE_NAMES = ("room", "location", "cleanliness", "dampness", "temperature", "fullness",
                        "lighting", "orientation", "owner", "cover", "wear", "smell", "stack", "motion",
                        "charge", "light_level", "noise", "reach", "visibility", "posture", "zone", "odor")
#: the LINK pickle's raw names of some roles (``kb/io/link_pickle.py`` renames them back)
RAW_NAMES = {"cleanliness": "purity", "fullness": "spatial_distribution", "location": "specific_place"}

MAX_PARENT_VALUES = 6        # values of an interaction parent (keeps the exact sum at <= 36 terms)
SPURIOUS = -5.0              # logit of a multi-valued value nothing favours


# ==== the network =====================================================================================

@dataclass
class RoleSpec:
    """One role of a world and where it sits in the network."""

    name: str
    level: str                         # "object" or "situation"
    n_values: int
    kind: str = "base"                 # "class", "base", "multi", "child" (of an interaction), "parent"
    noise: float = 0.0                 # label-noise rate (single-valued roles)
    missing: float = 0.0               # probability the role is absent from an observation
    group: int = -1                    # index into World.groups
    values: tuple[str, ...] = ()       # value names (default ``<role>_<j>``, see value_names)


@dataclass
class Group:
    """Roles that are dependent given the hub: one role, or interaction parents plus their child."""

    level: str
    roles: tuple[int, ...]             # role indices; for an interaction: (parent1[, parent2], child)
    kind: str = "base"                 # "class", "base", "multi", "sparse", "xor"
    three_way: bool = False            # interaction also depends jointly on the hub's class / state


@dataclass
class World(GeneratedWorld):
    """A generated world: its network (tables), its schema and its observations, all from ``seed``.

    Tables (true values, before label noise), hub axes first:
    ``p_z[c, z]``, ``p_s[c, z, s]``; per role ``table[r]``: base ``[c, z, v]`` / ``[c, s, v]``,
    multi-valued presence ``[c, z, v]`` / ``[c, s, v]``, interaction child ``[c|s, x1, x2, v]``
    (hub axis: class at object level, state at situation level; ``x2`` has size 1 with one parent);
    ``noise_matrix(r)[true, reported]``.
    """

    seed: int
    shape: Shape
    overrides: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        rng = np.random.default_rng([self.seed, 0xB0B])
        self.roles: list[RoleSpec] = []
        self.groups: list[Group] = []
        self._layout(rng)
        self._tables(rng)

    # ---- identity ---------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """``world-<seed>``: the data set name (``bayes`` applies to ``world-*``)."""
        return f"world-{self.seed}"

    @cached_property
    def schema(self) -> Schema:
        """The world's schema, named by :attr:`spec_name`."""
        roles = []
        for r in self.roles:
            aliases = (RAW_NAMES[r.name],) if r.name in RAW_NAMES else ()
            roles.append(Role(r.name, tuple(value_names(r)), multi_valued=r.kind == "multi",
                              mutable=r.level == "situation",
                              level="object" if r.level == "object" else "instance", aliases=aliases))
        pair = tuple(n for n in ("room", "location") if any(r.name == n and r.kind != "multi" for r in self.roles))
        return Schema(roles, name=self.spec_name, domain=Domain(search_targets=pair) if len(pair) == 2 else None)

    def describe(self) -> str:
        """One paragraph: shape and the network's groups."""
        s = self.shape
        lines = [f"{self.name}: {s.n_classes} classes x {s.n_subtypes} subtypes, {s.n_states} states, "
                 f"{len(self.roles)} roles ({sum(r.level == 'object' for r in self.roles)} object-level), "
                 f"{self.schema.n_values} values, {s.n_objects} objects, {len(self.observations)} observations, "
                 f"noise {s.noise}, missing {s.missing}"]
        for g in self.groups:
            names = [self.roles[i].name + f"({self.roles[i].n_values})" for i in g.roles]
            how = {"class": "= C", "base": "| hub", "multi": "multi-valued | hub"}.get(g.kind)
            if how is None:
                how = f"{g.kind} interaction{' x ' + ('class' if g.level == 'object' else 'state') if g.three_way else ''}"
                names = [" , ".join(names[:-1]) + " -> " + names[-1]]
            lines.append(f"  {g.level:<9} {' '.join(names)}  {how}")
        return "\n".join(lines)

    # ---- layout: roles, cardinalities, groups -----------------------------------------------------
    def _layout(self, rng: np.random.Generator) -> None:
        s = self.shape
        self._add_role(RoleSpec("class", "object", s.n_classes, "class", noise=s.noise / 3,
                                missing=s.missing / 4), Group("object", (), "class"))
        n_int_o = min(int(round(s.n_interactions * s.n_object_roles / (s.n_object_roles + s.n_situation_roles))),
                      s.n_object_roles // 3)
        n_multi_o = min(int(round(s.n_multi * s.n_object_roles / (s.n_object_roles + s.n_situation_roles))),
                        s.n_object_roles - 3 * n_int_o)
        n_int_s = min(s.n_interactions - n_int_o, s.n_situation_roles // 3)
        n_multi_s = max(0, min(s.n_multi - n_multi_o, s.n_situation_roles - 3 * n_int_s))
        for level, n, names, n_int, n_multi in (
                ("object", s.n_object_roles, OBJECT_ROLE_NAMES, n_int_o, n_multi_o),
                ("situation", s.n_situation_roles, SITUATION_ROLE_NAMES, n_int_s, n_multi_s)):
            pool = list(names)
            left = n
            for _ in range(n_int):
                kind = "xor" if rng.random() < 0.5 else "sparse"
                two = left >= 3 and rng.random() < 0.85
                kv = min(int(rng.integers(2, 4)), s.max_values) if kind == "xor" else 0
                k_par = [kv or min(int(rng.integers(2, MAX_PARENT_VALUES + 1)), s.max_values)
                         for _ in range(2 if two else 1)]
                k_child = kv or max(2, min(int(rng.integers(3, 13)), s.max_values))
                idx = []
                for k in k_par:
                    idx.append(self._add_role(self._spec(pool, level, k, "parent", rng), None))
                idx.append(self._add_role(self._spec(pool, level, k_child, "child", rng), None))
                self._attach(Group(level, tuple(idx), kind, three_way=bool(rng.random() < 0.5)))
                left -= len(idx)
            for _ in range(n_multi):
                k = min(int(rng.integers(4, 16)), max(4, s.max_values))
                self._add_role(self._spec(pool, level, k, "multi", rng), Group(level, (), "multi"))
                left -= 1
            for j in range(left):
                # the first situation role is the large one (LINK's location); others mostly small
                big = (level == "situation" and j == 0)
                k = s.max_values if big else int(round(math.exp(rng.uniform(math.log(2), math.log(12)))))
                k = max(2, min(k, s.max_values))
                self._add_role(self._spec(pool, level, k, "base", rng), Group(level, (), "base"))

    def _spec(self, pool: list[str], level: str, k: int, kind: str, rng: np.random.Generator) -> RoleSpec:
        name = pool.pop(0) if pool else f"{level[:3]}_role_{len(self.roles)}"
        s = self.shape
        return RoleSpec(name, level, k, kind, noise=0.0 if kind == "multi" else float(rng.uniform(0, 2 * s.noise)),
                        missing=float(min(rng.uniform(0, 2 * s.missing), 0.5)))

    def _add_role(self, spec: RoleSpec, group: Group | None) -> int:
        self.roles.append(spec)
        i = len(self.roles) - 1
        if group is not None:
            self._attach(replace(group, roles=(i,)))
        return i

    def _attach(self, group: Group) -> None:
        self.groups.append(group)
        for i in group.roles:
            self.roles[i].group = len(self.groups) - 1

    # ---- tables -----------------------------------------------------------------------------------
    def _tables(self, rng: np.random.Generator) -> None:
        s = self.shape
        nc, nz, ns = s.n_classes, s.n_subtypes, s.n_states
        self.p_c = np.full(nc, 1.0 / nc)
        self.p_z = softmax(rng.normal(0, 0.7, (nc, nz)))
        self.p_s = softmax(sparse_logits(rng, (nc, nz), ns, n_fav=(1, 3), strength=(1.0, 3.0), sd=0.4))
        self.table: dict[int, np.ndarray] = {}
        for g in self.groups:
            hub = (nc, nz) if g.level == "object" else (nc, ns)
            if g.kind == "class":
                continue
            if g.kind == "base":
                (r,) = g.roles
                k = self.roles[r].n_values
                n_fav = (1, 3) if k <= 12 else (2, max(3, k // 8))
                z = (sparse_logits(rng, hub[:1], k, n_fav, (2.0, 5.0), 0.3)[:, None, :]
                     + self._second(rng, g.level, hub, k, n_fav, (1.0, 3.0)))
                self.table[r] = softmax(z)
            elif g.kind == "multi":
                (r,) = g.roles
                k = self.roles[r].n_values
                z = (np.full(hub + (k,), SPURIOUS) + sparse_logits(rng, hub[:1], k, (1, 3), (5.0, 8.0), 0.3)[:, None, :]
                     + self._second(rng, g.level, hub, k, (0, 2), (2.0, 4.0)))
                self.table[r] = sigmoid(z)
            else:
                self._interaction(rng, g, hub)

    @staticmethod
    def _second(rng: np.random.Generator, level: str, hub: tuple[int, int], k: int, n_fav: tuple[int, int],
                strength: tuple[float, float]) -> np.ndarray:
        """The hub's second effect: a subtype effect within each class (object level; ``[c, z, v]``)
        or a state effect shared by all classes (situation level; ``[1, s, v]``)."""
        if level == "object":
            return sparse_logits(rng, hub, k, (0, 2), strength, 0.3)
        return sparse_logits(rng, hub[1:], k, n_fav, strength, 0.2)[None]

    def _interaction(self, rng: np.random.Generator, g: Group, hub: tuple[int, int]) -> None:
        *parents, child = g.roles
        kp = [self.roles[p].n_values for p in parents]
        kc = self.roles[child].n_values
        n_h = hub[0] if g.level == "object" else hub[1]             # class or state drives three-way
        for p, k in zip(parents, kp):
            if g.kind == "xor":    # near-uniform parents: the xor is invisible to pairwise statistics
                self.table[p] = softmax(rng.normal(0, 0.25, hub + (k,)))
            else:
                self.table[p] = softmax(sparse_logits(rng, hub[:1], k, (1, 2), (1.0, 3.0), 0.4)[:, None, :]
                                         + rng.normal(0, 0.3, hub + (k,)))
        k1, k2 = kp[0], (kp[1] if len(kp) > 1 else 1)
        if g.kind == "xor":
            a, b = rng.permutation(k1) % kc, rng.permutation(k2) % kc
            gh = rng.integers(0, kc, n_h) if g.three_way else np.zeros(n_h, dtype=np.int64)
            target = (gh[:, None, None] + a[None, :, None] + b[None, None, :]) % kc     # [h, x1, x2]
            z = rng.normal(0, 0.2, (n_h, k1, k2, kc))
            z += float(rng.uniform(3.0, 5.0)) * np.eye(kc)[target]
        else:
            z = (sparse_logits(rng, (k1,), kc, (1, 2), (1.0, 2.5), 0.3)[None, :, None, :]
                 + sparse_logits(rng, (k2,), kc, (0, 2), (1.0, 2.5), 0.3)[None, None, :, :])
            cells = (n_h, k1, k2) if g.three_way else (1, k1, k2)
            joint = sparse_logits(rng, cells, kc, (0, 1), (2.5, 4.5), 0.2)
            z = z + np.broadcast_to(joint, (n_h, k1, k2, kc))
        self.table[child] = softmax(z)

    # ---- sampling ---------------------------------------------------------------------------------
    @cached_property
    def observations(self) -> list[Observation]:
        """The world's situated observations (deterministic from the seed)."""
        return self.sample(np.random.default_rng([self.seed, 0xDA7A]))

    def sample(self, rng: np.random.Generator, n_objects_per_class: int | None = None,
               object_offset: int = 0) -> list[Observation]:
        """Draw objects (classes stratified: ``objects_per_class`` each, shuffled) and their situated
        instances (3-30 each, mean ``instances_per_object``)."""
        s = self.shape
        opc = n_objects_per_class or s.objects_per_class
        classes = rng.permutation(np.repeat(np.arange(s.n_classes), opc))
        counts = np.clip(rng.poisson(s.instances_per_object - 3, len(classes)) + 3, 3, 30)
        return self.draw_instances(rng, classes, counts, object_offset)

    def value_names_of(self, r: int) -> list[str]:
        return value_names(self.roles[r])

    def draw_object(self, rng: np.random.Generator, c: int) -> dict:
        """The true values of one new object of class ``c``: role index -> value index (a set of
        indices for a multi-valued role), and ``"_z"`` its subtype (the temporal worlds use it)."""
        return self._draw_object(rng, c)

    def draw_situation(self, rng: np.random.Generator, c: int, obj: dict) -> dict:
        return {**obj, **self._draw_situation(rng, c, obj["_z"])}

    def _draw_object(self, rng: np.random.Generator, c: int) -> dict:
        z = int(rng.choice(self.shape.n_subtypes, p=self.p_z[c]))
        out: dict = {"_z": z, 0: c}
        self._draw_level(rng, "object", (c, z), c, out)
        return out

    def _draw_situation(self, rng: np.random.Generator, c: int, z: int) -> dict:
        s = int(rng.choice(self.shape.n_states, p=self.p_s[c, z]))
        out: dict = {"_s": s}                # the state, like the object's "_z" (not a role: never reported)
        self._draw_level(rng, "situation", (c, s), s, out)
        return out

    def _draw_level(self, rng: np.random.Generator, level: str, hub: tuple[int, int], h: int, out: dict) -> None:
        for g in self.groups:
            if g.level != level or g.kind == "class":
                continue
            if g.kind == "multi":
                (r,) = g.roles
                out[r] = nonempty_bernoulli(rng, self.table[r][hub])
                continue
            *parents, child = g.roles if g.kind in ("sparse", "xor") else (*g.roles, None)
            for p in parents:
                out[p] = int(rng.choice(self.roles[p].n_values, p=self.table[p][hub]))
            if child is not None:
                x2 = out[parents[1]] if len(parents) > 1 else 0
                p = self.table[child][h, out[parents[0]], x2]
                out[child] = int(rng.choice(len(p), p=p))


# ==== public API ======================================================================================

def generate_world(seed: int, **shape: Any) -> World:
    """The world of ``seed``; shape parameters not given are drawn from the seed (``draw_shape``)."""
    check_shape("world", shape, Shape)
    drawn = draw_shape(seed)
    return World(int(seed), replace(drawn, **shape), dict(sorted(shape.items())))


def family(name: str) -> list[World]:
    """``family("dev")``: seeds 0-9, for choosing defaults. ``family("test")``: seeds 100-119, shapes
    drawn the same way, for the figures to quote (choose nothing on it)."""
    return [generate_world(s) for s in family_seeds(name)]


def world_from_schema_name(name: str) -> World | None:
    """The world a schema name like ``world-7`` or ``world-7 {"n_classes": 5}`` names, else None."""
    parsed = parse_world_name(name, "world-")
    return None if parsed is None else generate_world(parsed[0], **parsed[1])


def value_names(spec: RoleSpec) -> list[str]:
    """Value names of a role: ``<role>_<j>`` (``class_0``, ``room_3``); role-scoped like every value."""
    if spec.values:
        return list(spec.values)
    width = len(str(spec.n_values - 1))
    return [f"{spec.name}_{j:0{width}d}" for j in range(spec.n_values)]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m linkkb.ontology.generators.family [dev|test|SEED...]``: one line per world, or ``--describe``."""
    import argparse

    ap = argparse.ArgumentParser(description="Describe generated worlds.")
    ap.add_argument("which", nargs="*", default=["dev"], help="dev, test or seeds")
    ap.add_argument("--describe", action="store_true", help="print each world's network")
    args = ap.parse_args(argv)
    seeds: list[int] = []
    for w in args.which:
        seeds.extend(family_seeds(w) if w in ("dev", "test") else [int(w)])
    print(f"{'world':<10} {'classes':>7} {'sub':>3} {'states':>6} {'roles':>5} {'values':>6} {'objects':>7} "
          f"{'obs':>5} {'multi':>5} {'inter':>5} {'noise':>5} {'miss':>5}")
    for seed in seeds:
        w = generate_world(seed)
        s = w.shape
        kinds = [g.kind for g in w.groups]
        print(f"{w.name:<10} {s.n_classes:>7} {s.n_subtypes:>3} {s.n_states:>6} {len(w.roles):>5} "
              f"{w.schema.n_values:>6} {s.n_objects:>7} {len(w.observations):>5} {kinds.count('multi'):>5} "
              f"{kinds.count('sparse') + kinds.count('xor'):>5} {s.noise:>5.3f} {s.missing:>5.3f}")
        if args.describe:
            print(w.describe())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
