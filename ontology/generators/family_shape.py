"""The shape of a generated world (how many classes, roles, values, objects; how noisy), and how a
seed draws a varied one: the few numbers :func:`linkkb.ontology.generators.family.generate_world`
builds a network from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Shape:
    """The few numbers a world is drawn from; ``draw_shape(seed)`` draws all of them from the seed."""

    n_classes: int = 8                 # 4-40
    n_object_roles: int = 6            # object-level roles besides class
    n_situation_roles: int = 5         # situation-level roles (object + situation + class: 6-24)
    n_subtypes: int = 2                # object subtypes per class (latent Z); 1 = none
    n_states: int = 4                  # situation states (latent S); 1 = none
    objects_per_class: int = 8         # 2-20
    instances_per_object: float = 12   # mean situated instances per object (each 3-30)
    max_values: int = 40               # values of the largest role (2-120)
    n_multi: int = 1                   # multi-valued roles
    n_interactions: int = 2            # interaction groups (n-ary roles)
    noise: float = 0.03                # mean label-noise rate of a role
    missing: float = 0.08              # mean missing rate of a role

    def __post_init__(self) -> None:
        checks = [("n_classes", 2, 60), ("n_object_roles", 1, 30), ("n_situation_roles", 1, 30),
                  ("n_subtypes", 1, 4), ("n_states", 1, 6), ("objects_per_class", 1, 500),
                  ("instances_per_object", 1, 30), ("max_values", 2, 200), ("n_multi", 0, 6),
                  ("n_interactions", 0, 8), ("noise", 0.0, 0.5), ("missing", 0.0, 0.6)]
        for name, lo, hi in checks:
            v = getattr(self, name)
            if not lo <= v <= hi:
                raise ValueError(f"world shape: {name} = {v} is outside {lo}..{hi}")

    @property
    def n_objects(self) -> int:
        return self.n_classes * self.objects_per_class


def draw_shape(seed: int) -> Shape:
    """A varied shape drawn from ``seed``, sized so that most worlds hold about 1,000 situated
    instances (300-3,000) of 30-300 objects, and a reasoner trains on one in well under a minute."""
    rng = np.random.default_rng([seed, 0x5EED])
    n_classes = int(round(math.exp(rng.uniform(math.log(4), math.log(40)))))
    n_roles = int(rng.integers(6, 25))                           # class included
    n_obj = max(2, int(round((n_roles - 1) * rng.uniform(0.4, 0.65))))
    n_sit = max(2, n_roles - 1 - n_obj)
    lo, hi = max(2, math.ceil(30 / n_classes)), min(20, 300 // n_classes)
    opc = int(rng.integers(lo, max(lo, hi) + 1))
    n_target = float(np.clip(math.exp(rng.normal(math.log(1000), 0.45)), 300, 3000))
    ipo = float(np.clip(n_target / (n_classes * opc), 3, 30))
    return Shape(
        n_classes=n_classes, n_object_roles=n_obj, n_situation_roles=n_sit,
        n_subtypes=int(rng.integers(1, 5)), n_states=int(rng.integers(2, 7)),
        objects_per_class=opc, instances_per_object=round(ipo, 2),
        max_values=int(round(math.exp(rng.uniform(math.log(8), math.log(120))))),
        n_multi=int(rng.integers(0, 4)), n_interactions=int(rng.integers(1, 4)),
        noise=round(float(rng.uniform(0.0, 0.08)), 3), missing=round(float(rng.uniform(0.0, 0.2)), 3))
