"""What the world generators share: sampling primitives (the ontology layer imports nothing of ours,
so these cannot come from ``linkkb.reasoners.numpy_ops``), and the part of a generated world common to
the families (seeds, names, reporting, drawing instances, data sets)."""

from __future__ import annotations

import json
from dataclasses import fields
from typing import Any, Sequence

import numpy as np

from ..dataset import Dataset
from ..types import Observation


def softmax(z: np.ndarray, axis: int = -1) -> np.ndarray:
    """Softmax along ``axis``, shifted by the maximum for stability."""
    z = z - z.max(axis=axis, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=axis, keepdims=True)


def sigmoid(z: np.ndarray) -> np.ndarray:
    """The logistic function, elementwise."""
    return 1.0 / (1.0 + np.exp(-z))


def nonempty_bernoulli(rng: np.random.Generator, p: np.ndarray) -> list[int]:
    """Indices present under independent Bernoullis ``p``, conditioned on at least one (rejection)."""
    while True:
        hit = np.flatnonzero(rng.random(len(p)) < p)
        if len(hit):
            return hit.tolist()


def sparse_logits(rng: np.random.Generator, cells: Sequence[int], k: int, n_fav: tuple[int, int],
                  strength: tuple[float, float], sd: float) -> np.ndarray:
    """Logits ``cells + (k,)``: each cell favours between n_fav[0] and n_fav[1] random values by
    U(strength), plus N(0, sd) on every logit."""
    cells = tuple(cells)
    z = rng.normal(0.0, sd, cells + (k,))
    flat = z.reshape(-1, k)
    for row in flat:
        m = int(rng.integers(n_fav[0], min(n_fav[1], k) + 1))
        if m:
            row[rng.choice(k, m, replace=False)] += rng.uniform(*strength, m)
    return z


# ---- what the generated world families share ---------------------------------------------------------

DEV_SEEDS = tuple(range(0, 10))       # for choosing defaults
TEST_SEEDS = tuple(range(100, 120))   # for the figures to quote (choose nothing on them)


def world_seeds(name: str) -> tuple[int, ...]:
    """The seeds of a family of generated worlds (``dev`` or ``test``)."""
    seeds = {"dev": DEV_SEEDS, "test": TEST_SEEDS}
    if name not in seeds:
        raise ValueError(f"unknown world family {name!r}; use 'dev' (seeds 0-9) or 'test' (seeds 100-119)")
    return seeds[name]


def check_shape(what: str, shape: dict[str, Any], shape_type: type) -> None:
    """Refuse a shape parameter that ``shape_type`` (a dataclass) does not have, naming the nearest."""
    valid = {f.name for f in fields(shape_type)}
    unknown = sorted(set(shape) - valid)
    if unknown:
        from ..errors import suggest

        near = suggest(unknown[0], sorted(valid))
        raise ValueError(f"unknown {what} shape parameter {unknown[0]!r}"
                         + (f" (did you mean {near[0]!r}?)" if near else "") + f"; valid: {', '.join(sorted(valid))}")


def parse_world_name(name: str, prefix: str) -> tuple[int, dict[str, Any]] | None:
    """(seed, shape overrides) of a schema name like ``<prefix>7`` or ``<prefix>7 {"n_classes": 5}``,
    else None."""
    if not name.startswith(prefix):
        return None
    head, _, rest = name.partition(" ")
    try:
        return int(head[len(prefix):]), (json.loads(rest) if rest else {})
    except (ValueError, json.JSONDecodeError):
        return None


class GeneratedWorld:
    """The part of a generated world both families share: identity from (seed, overrides), label
    noise, reporting of true values, drawing objects and their situated instances, data sets.

    A subclass (a dataclass) has ``seed``, ``overrides``, ``name``, ``observations``, ``roles`` (each
    with name, kind, n_values, noise, missing) and provides :meth:`value_names_of`,
    :meth:`draw_object` and :meth:`draw_situation`.
    """

    seed: int
    overrides: dict[str, Any]
    roles: list
    name: str
    observations: list[Observation]

    @property
    def spec(self) -> dict[str, Any]:
        """What regenerates this world: its generator called with ``**spec``."""
        return {"seed": self.seed, **self.overrides}

    @property
    def spec_name(self) -> str:
        """The schema name that carries the spec (``world-7`` or ``world-7 {"n_classes": 5}``), so that
        ``bayes`` can rebuild the network from a schema file alone."""
        return self.name + (" " + json.dumps(self.overrides, sort_keys=True) if self.overrides else "")

    def noise_matrix(self, r: int) -> np.ndarray:
        """``[true, reported]``: the label-noise channel of role ``r`` (identity for multi-valued)."""
        k, eps = self.roles[r].n_values, self.roles[r].noise
        return (1.0 - eps) * np.eye(k) + eps / k

    def value_names_of(self, r: int) -> list[str]:
        """The value names of role ``r``."""
        raise NotImplementedError

    def draw_object(self, rng: np.random.Generator, c: int) -> dict:
        """The true object-level values of one new object of class ``c`` (role index -> value index,
        a list of indices for a multi-valued role)."""
        raise NotImplementedError

    def draw_situation(self, rng: np.random.Generator, c: int, obj: dict) -> dict:
        """The true values of one situated instance of the object ``obj`` (its object-level values
        included)."""
        raise NotImplementedError

    def is_reported(self, rng: np.random.Generator, r: int, true: dict) -> bool:
        """Whether role ``r`` of ``true`` is reported: missing at random."""
        return rng.random() >= self.roles[r].missing

    def report_pairs(self, rng: np.random.Generator, true: dict) -> list[tuple[str, str]]:
        """The observed pairs of the true values ``true`` (role index -> value id, or ids for a
        multi-valued role): roles left unreported (:meth:`is_reported`), label noise on single-valued
        roles."""
        pairs: list[tuple[str, str]] = []
        for r, spec in enumerate(self.roles):
            if not self.is_reported(rng, r, true):
                continue
            names = self.value_names_of(r)
            if spec.kind == "multi":
                pairs.extend((spec.name, names[v]) for v in true[r])
                continue
            v = true[r]
            if rng.random() < spec.noise:
                v = int(rng.integers(spec.n_values))
            pairs.append((spec.name, names[v]))
        return pairs

    def draw_instances(self, rng: np.random.Generator, classes: Sequence[int], counts: Sequence[int],
                       object_offset: int = 0) -> list[Observation]:
        """Objects of the given classes, ``counts[i]`` situated instances of the i-th, as observed."""
        out: list[Observation] = []
        for i, (c, n) in enumerate(zip(classes, counts)):
            oid = object_offset + i
            obj = self.draw_object(rng, int(c))
            for j in range(int(n)):
                true = self.draw_situation(rng, int(c), obj)
                out.append(Observation(tuple(self.report_pairs(rng, true)), str(oid), f"{oid}-{j}"))
        return out

    def dataset(self) -> Dataset:
        """All observations encoded against the world's schema (named after the world)."""
        return Dataset.from_observations(self.schema, self.observations, name=self.name)

    def split(self, seed: int = 0, fractions: tuple[float, float, float] = (0.7, 0.15, 0.15)
              ) -> tuple[Dataset, Dataset, Dataset]:
        """Object-level train / valid / test split made with ``seed`` (no object in two splits)."""
        return self.dataset().split(seed, fractions)
