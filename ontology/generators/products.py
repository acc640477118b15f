"""A second family of generated worlds, built another way: products whose roles depend on each other.

Why: defaults chosen on one generated family (``linkkb.ontology.generators.family``) need not carry
to data of another construction. This family is written from the paper's description of its data:
60-300 products (physical objects) with class-level tendencies, each seen in several situated
instances; per-product fixed properties (material, colour, shape, size, ...) and per-instance
situational ones (room, location, cleanliness, dampness, temperature, fullness); dependencies between
them like the paper's examples; many values per role; roles that are absent. ``products("dev")``
(seeds 0-9) is for choosing defaults, ``products("test")`` (seeds 100-119) for quoting figures.

How it differs from the first family
------------------------------------
The first family hangs every role on latent hubs (class x subtype for an object, class x situation
state for an instance), with xor-like interactions among a few roles. Here nothing is latent but the
class: the roles form a **directed tree given the class**. Each role has the class and at most one
other role as parents, ``P(x | class, parent)``, and a parent may sit on the other level (material ->
dampness: a situation depends on the product's fixed properties directly, not through a hub state).
The tables are a class tendency plus a parent effect plus a sparse class-specific parent effect
(glass cups and glass bottles need not agree). Locations nest in rooms: each location has a home
room (sometimes two), and the class favours a few locations. Multi-valued roles (colour, shape,
dimension, physical property) are leaves: independent presences given (class, parent), at least one
value present. The class prior is not uniform, products per class vary, and a role such as fullness
is **reported only for container classes** (absent, not missing at random: its absence depends on the
class). Besides, every single-valued role is reported through a label-noise channel, and every role
is missing at random with a small rate.

Exact inference (``linkkb.reasoners.bayes_products``)
-----------------------------------------------------
For a situated instance of a new product, given the class the network is a tree, so the posterior of
the target role is one upward pass of messages (each role's evidence times its children's messages,
summed over its values through its table) and one downward pass along the path from the class to the
target, vectorised over queries and classes, then summed over the class. A reported role multiplies
the class weight by its reporting probability (``applies``), and so does the asked role: a query
about fullness says the product is a container.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Sequence

import numpy as np

from ..schema import Role, Schema
from ..types import Observation
from .products_vocab import TEMPLATE, RoleTemplate, value_names
from .sampling import (DEV_SEEDS, TEST_SEEDS, GeneratedWorld, check_shape, nonempty_bernoulli, parse_world_name,
                       sigmoid, softmax, sparse_logits)
from .sampling import world_seeds as product_seeds

GENERATOR_VERSION = "1.0"
PREFIX = "products-"
APPLIES, NOT_APPLIES = 0.97, 0.03     # P(reported | container class), P(reported | other class)


@dataclass(frozen=True)
class ProductShape:
    """The few numbers a product world is drawn from."""

    n_classes: int = 11
    n_products: int = 100
    instances_per_product: float = 10.0
    noise: float = 0.03
    missing: float = 0.05
    tendency: float = 1.0             # strength of class tendencies against parent effects
    max_roles: int = 0                # keep at most this many roles besides the class (0: as drawn)
    max_values: int = 0               # cap every role's number of values (0: as drawn; tests use 2-3)

    def __post_init__(self) -> None:
        for name, lo, hi in (("n_classes", 2, 24), ("n_products", 2, 2000), ("instances_per_product", 1, 40),
                             ("noise", 0.0, 0.5), ("missing", 0.0, 0.6), ("tendency", 0.1, 3.0),
                             ("max_roles", 0, len(TEMPLATE)), ("max_values", 0, 200)):
            if not lo <= getattr(self, name) <= hi:
                raise ValueError(f"product world shape: {name} = {getattr(self, name)} is outside {lo}..{hi}")

    @property
    def n_objects(self) -> int:
        return self.n_products

    @property
    def objects_per_class(self) -> int:
        return max(1, round(self.n_products / self.n_classes))


def draw_product_shape(seed: int) -> ProductShape:
    """A varied shape from ``seed``: 6-24 classes, 60-300 products, about 1,000 situated instances."""
    rng = np.random.default_rng([seed, 0x9A0D])
    n_classes = int(round(math.exp(rng.uniform(math.log(6), math.log(24)))))
    n_products = int(round(math.exp(rng.uniform(math.log(60), math.log(300)))))
    target = float(np.clip(math.exp(rng.normal(math.log(1000), 0.4)), 400, 2500))
    return ProductShape(n_classes=n_classes, n_products=n_products,
                        instances_per_product=round(float(np.clip(target / n_products, 3, 25)), 2),
                        noise=round(float(rng.uniform(0.0, 0.08)), 3), missing=round(float(rng.uniform(0.0, 0.12)), 3),
                        tendency=round(float(rng.uniform(0.6, 1.4)), 2))


@dataclass
class ProductRole:
    """One role of a product world: where it sits in the tree and how it is reported."""

    name: str
    level: str                        # "object" or "situation"
    n_values: int
    kind: str = "base"                # "class", "base" or "multi"
    parent: int = -1                  # role index of the parent (-1: the class alone)
    noise: float = 0.0
    missing: float = 0.0
    containers_only: bool = False


@dataclass
class ProductWorld(GeneratedWorld):
    """A product world: its tree-shaped network, its schema and its observations, all from ``seed``.

    Tables: ``p_c[c]``; per role ``table[r]`` ``[c, parent value, value]`` (parent axis of size 1
    for a child of the class alone; for a multi-valued role, the presence probability of each value);
    ``applies[r][c]`` the probability that role ``r`` is reported for class ``c`` (before missingness);
    ``noise_matrix(r)[true, reported]``.
    """

    seed: int
    shape: ProductShape
    overrides: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        rng = np.random.default_rng([self.seed, 0xF00D])
        self.roles: list[ProductRole] = []
        self._layout(rng)
        self._tables(rng)

    # ---- identity ---------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """``products-<seed>`` (``bayes`` recognises it)."""
        return f"{PREFIX}{self.seed}"

    @cached_property
    def schema(self) -> Schema:
        """The world's schema, named by :attr:`spec_name`."""
        from .family import RAW_NAMES

        roles = [Role(r.name, tuple(value_names(r.name, r.n_values)), multi_valued=r.kind == "multi",
                      mutable=r.level == "situation", level="object" if r.level == "object" else "instance",
                      aliases=(RAW_NAMES[r.name],) if r.name in RAW_NAMES else ())
                 for r in self.roles]
        return Schema(roles, name=self.spec_name)

    def describe(self) -> str:
        """One paragraph: shape and the tree."""
        s = self.shape
        lines = [f"{self.name}: {s.n_classes} classes ({int((self.container > 0).sum())} containers), "
                 f"{s.n_products} products, {len(self.observations)} observations, {len(self.roles)} roles, "
                 f"{self.schema.n_values} values, noise {s.noise}, missing {s.missing}, tendency {s.tendency}"]
        for r in self.roles[1:]:
            parent = self.roles[r.parent].name if r.parent >= 0 else "class"
            lines.append(f"  {r.level:<9} {r.name}({r.n_values}){' multi' if r.kind == 'multi' else ''} <- "
                         f"class{', ' + parent if r.parent >= 0 else ''}{'  containers only' if r.containers_only else ''}")
        return "\n".join(lines)

    # ---- layout -----------------------------------------------------------------------------------
    def _layout(self, rng: np.random.Generator) -> None:
        s = self.shape
        self.roles.append(ProductRole("class", "object", s.n_classes, "class", noise=s.noise / 3,
                                      missing=s.missing / 4))
        index: dict[str, int] = {}
        for t in TEMPLATE:
            if (t.optional and rng.random() < 0.2) or (s.max_roles and len(index) >= s.max_roles):
                continue
            index[t.name] = len(self.roles)
            self.roles.append(self._role(t, index, rng))

    def _role(self, t: RoleTemplate, index: dict[str, int], rng: np.random.Generator) -> ProductRole:
        s = self.shape
        k = int(rng.integers(t.values[0], t.values[1] + 1))
        k = min(k, s.max_values) if s.max_values else k
        choices = [p for p in t.parents if p is None or p in index]
        parent = choices[int(rng.integers(len(choices)))] if choices else None
        return ProductRole(t.name, t.level, k, "multi" if t.multi else "base",
                           parent=index[parent] if parent is not None else -1,
                           noise=0.0 if t.multi else float(rng.uniform(0, 2 * s.noise)),
                           missing=float(min(rng.uniform(0, 2 * s.missing), 0.5)), containers_only=t.containers_only)

    # ---- tables -----------------------------------------------------------------------------------
    def _tables(self, rng: np.random.Generator) -> None:
        s = self.shape
        nc = s.n_classes
        self.p_c = rng.dirichlet(np.full(nc, 4.0))
        self.container = rng.random(nc) < 0.45
        self.container[int(rng.integers(nc))] = True
        self.table: dict[int, np.ndarray] = {}
        self.applies: dict[int, np.ndarray] = {}
        for i, r in enumerate(self.roles):
            self.applies[i] = (np.where(self.container, APPLIES, NOT_APPLIES) if r.containers_only
                               else np.ones(nc))
            if r.kind == "class":
                continue
            kp = self.roles[r.parent].n_values if r.parent >= 0 else 1
            self.table[i] = self._multi_table(rng, nc, kp, r) if r.kind == "multi" else \
                self._single_table(rng, nc, kp, r)

    def _single_table(self, rng: np.random.Generator, nc: int, kp: int, r: ProductRole) -> np.ndarray:
        k, tend = r.n_values, self.shape.tendency
        n_fav = (1, 3) if k <= 12 else (3, max(4, k // 5))
        z = tend * sparse_logits(rng, (nc,), k, n_fav, (1.5, 4.0), 0.5)[:, None, :]
        if r.parent >= 0:
            if r.name == "location":                  # locations nest in rooms
                home = rng.integers(0, kp, k)
                z_p = np.full((kp, k), -2.0) + rng.normal(0, 0.3, (kp, k))
                z_p[home, np.arange(k)] = 3.0
                second = rng.random(k) < 0.25
                z_p[rng.integers(0, kp, k)[second], np.flatnonzero(second)] = 2.0
            else:
                z_p = sparse_logits(rng, (kp,), k, (1, 2), (1.5, 4.0), 0.3)
            z = z + z_p[None] + sparse_logits(rng, (nc, kp), k, (0, 1), (1.5, 3.5), 0.2)
        return softmax(np.broadcast_to(z, (nc, kp, k)).copy())

    def _multi_table(self, rng: np.random.Generator, nc: int, kp: int, r: ProductRole) -> np.ndarray:
        k, tend = r.n_values, self.shape.tendency
        z = -3.5 + tend * sparse_logits(rng, (nc,), k, (1, 3), (2.5, 5.5), 0.4)[:, None, :]
        if r.parent >= 0:
            z = z + sparse_logits(rng, (kp,), k, (1, 2), (2.0, 4.0), 0.3)[None]
        return sigmoid(np.broadcast_to(z, (nc, kp, k)).copy())

    # ---- sampling ---------------------------------------------------------------------------------
    @cached_property
    def observations(self) -> list[Observation]:
        """The world's situated observations (deterministic from the seed)."""
        return self.sample(np.random.default_rng([self.seed, 0xDA7A, 2]))

    def sample(self, rng: np.random.Generator, n_products: int | None = None,
               object_offset: int = 0) -> list[Observation]:
        """Draw products (class from the prior) and their situated instances (2-40 each)."""
        s = self.shape
        n = n_products or s.n_products
        classes = rng.choice(s.n_classes, n, p=self.p_c)
        counts = np.clip(rng.poisson(max(s.instances_per_product - 2, 0.5), n) + 2, 2, 40)
        return self.draw_instances(rng, classes.tolist(), counts.tolist(), object_offset)

    def value_names_of(self, r: int) -> list[str]:
        return value_names(self.roles[r].name, self.roles[r].n_values)

    def draw_object(self, rng: np.random.Generator, c: int) -> dict:
        return self._draw(rng, c, "object", {0: c})

    def draw_situation(self, rng: np.random.Generator, c: int, obj: dict) -> dict:
        return self._draw(rng, c, "situation", dict(obj))

    def is_reported(self, rng: np.random.Generator, r: int, true: dict) -> bool:
        """Whether role ``r`` is reported: a role not reported for the class is left out (the
        class's reporting probability), then roles are missing at random."""
        return rng.random() < self.applies[r][true[0]] and rng.random() >= self.roles[r].missing

    def _draw(self, rng: np.random.Generator, c: int, level: str, out: dict) -> dict:
        for i, r in enumerate(self.roles):
            if r.level != level or r.kind == "class":
                continue
            x = out[r.parent] if r.parent >= 0 else 0
            p = self.table[i][c, x]
            out[i] = nonempty_bernoulli(rng, p) if r.kind == "multi" else int(rng.choice(len(p), p=p))
        return out


# ==== public API ======================================================================================

def generate_products(seed: int, **shape: Any) -> ProductWorld:
    """The product world of ``seed``; shape parameters not given are drawn from the seed."""
    from dataclasses import replace

    check_shape("product world", shape, ProductShape)
    return ProductWorld(int(seed), replace(draw_product_shape(seed), **shape), dict(sorted(shape.items())))


def products(name: str) -> list[ProductWorld]:
    """``products("dev")``: seeds 0-9, for choosing defaults; ``products("test")``: seeds 100-119."""
    return [generate_products(s) for s in product_seeds(name)]


def products_from_schema_name(name: str) -> ProductWorld | None:
    """The world a schema name like ``products-7`` or ``products-7 {"n_products": 80}`` names, else None."""
    parsed = parse_world_name(name, PREFIX)
    return None if parsed is None else generate_products(parsed[0], **parsed[1])


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m linkkb.ontology.generators.products [dev|test|SEED...] [--describe]``."""
    import argparse

    ap = argparse.ArgumentParser(description="Describe generated product worlds.")
    ap.add_argument("which", nargs="*", default=["dev"], help="dev, test or seeds")
    ap.add_argument("--describe", action="store_true", help="print each world's tree")
    args = ap.parse_args(argv)
    seeds: list[int] = []
    for w in args.which:
        seeds.extend(product_seeds(w) if w in ("dev", "test") else [int(w)])
    print(f"{'world':<13} {'classes':>7} {'products':>8} {'obs':>5} {'roles':>5} {'values':>6} {'noise':>5} {'miss':>5}")
    for seed in seeds:
        w = generate_products(seed)
        s = w.shape
        print(f"{w.name:<13} {s.n_classes:>7} {s.n_products:>8} {len(w.observations):>5} {len(w.roles):>5} "
              f"{w.schema.n_values:>6} {s.noise:>5.3f} {s.missing:>5.3f}")
        if args.describe:
            print(w.describe())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
