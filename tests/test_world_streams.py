"""A generated world is the same data on every run and every version of the generators: the results in
docs/results were measured on these worlds, so a change to how a world is drawn (the order of the
random draws included) must show here, with the results rerun, rather than pass unnoticed.

The digests cover each world's schema and every observation (ids and reported pairs). numpy's
``Generator`` streams are the same on every machine; a numpy release that changed one would show here
too, and the results would need the same rerun."""

from __future__ import annotations

import hashlib
import json

import pytest

from linkkb.ontology.generators.family import generate_world
from linkkb.ontology.generators.products import generate_products

DIGESTS = [(generate_world, 0, "b6a6cb041ece5a85"), (generate_world, 101, "205609d378fda7c6"),
           (generate_products, 0, "4b99b769094b2f56"), (generate_products, 101, "feae3ffc68d24091")]


def digest(world) -> str:
    rows = [[o.object_id, o.instance_id, [list(p) for p in o.pairs]] for o in world.observations]
    return hashlib.sha256(json.dumps([world.schema.name, world.schema.value_names, rows]).encode()).hexdigest()[:16]


@pytest.mark.parametrize("generate, seed, expected", DIGESTS, ids=lambda x: getattr(x, "__name__", str(x)))
def test_a_generated_world_is_drawn_as_before(generate, seed, expected):
    assert digest(generate(seed)) == expected


def test_the_digest_sees_one_changed_report():
    w = generate_world(0)
    before = digest(w)
    first = w.observations[0]
    w.observations[0] = type(first)(first.pairs[1:], first.object_id, first.instance_id)
    assert digest(w) != before
