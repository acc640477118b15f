"""A small log-linear world shared by the training tests: class decides material; dampness and
class each shift the room (a sponge is rarely in the kitchen, a wet thing often in the bathroom)."""

from __future__ import annotations

import numpy as np

from linkkb.ontology import Dataset, Observation, Role, Schema

CLASSES = ("cup", "fork", "sponge", "plate")
MATERIAL = {"cup": "glass", "fork": "metal", "sponge": "foam", "plate": "ceramic"}


def loglin_schema(n_classes: int = 3) -> Schema:
    """The world's schema with its first ``n_classes`` classes (3 or 4)."""
    classes = CLASSES[:n_classes]
    return Schema([Role("class", classes), Role("material", tuple(MATERIAL[c] for c in classes)),
                   Role("dampness", ("dry", "wet")), Role("room", ("kitchen", "bathroom", "garage"))], name="loglin")


def loglin_world(schema: Schema, n_objects: int, seed: int) -> Dataset:
    """``n_objects`` objects (classes in turn), 4 situated instances each, drawn with ``seed``."""
    classes = schema.roles[schema.role_id("class")].values
    rng = np.random.default_rng(seed)
    obs = []
    for o in range(n_objects):
        c = classes[o % len(classes)]
        for k in range(4):
            damp = ("dry", "wet")[rng.integers(2)]
            z = np.array([1.5 if c != "sponge" else 0.0, 1.5 * (damp == "wet"), 1.0 * (c == "sponge")])
            room = ("kitchen", "bathroom", "garage")[rng.choice(3, p=np.exp(z) / np.exp(z).sum())]
            obs.append(Observation.make({"class": c, "material": MATERIAL[c], "dampness": damp, "room": room},
                                        object_id=f"{seed}-{o}", instance_id=f"{seed}-{o}-{k}"))
    return Dataset.from_observations(schema, obs, name="loglin")
