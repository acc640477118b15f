"""The built-in household world: scale, structure, the percentile bins, determinism, shipped data."""

from __future__ import annotations

import json
from collections import defaultdict

import numpy as np
import pytest

from linkkb.ontology import Dataset
from linkkb.ontology.generators import household as W

MULTI = W.MULTI_ROLES


@pytest.fixture(scope="module")
def shipped():
    return W.load_observations()


@pytest.fixture(scope="module")
def household():
    return W.HouseholdWorld()


def by_object(observations):
    out = defaultdict(list)
    for o in observations:
        out[o.object_id].append(o)
    return out


def test_scale_like_link(shipped, schema):
    objects = by_object(shipped)
    assert len(shipped) == 1457
    assert len(objects) == 98
    classes = defaultdict(set)
    for oid, insts in objects.items():
        classes[insts[0].values("class")[0]].add(oid)
    assert sorted(classes) == sorted(schema.role("class").values)            # all 11 classes
    assert all(8 <= len(v) <= 10 for v in classes.values())                # about 9 objects a class
    assert min(len(v) for v in objects.values()) >= W.MIN_INSTANCES
    assert len({o.instance_id for o in shipped}) == 1457
    Dataset.from_observations(schema, shipped, name="household")           # every pair is in the schema


def test_object_level_roles_shared_by_instances(shipped, schema):
    object_roles = [r.name for r in schema.roles if r.level == "object"]
    assert set(object_roles) == set(W.OBJECT_ROLES)
    for insts in by_object(shipped).values():
        first = {r: sorted(insts[0].values(r)) for r in object_roles}
        for o in insts[1:]:
            assert {r: sorted(o.values(r)) for r in object_roles} == first
    # instance-level roles do vary within objects
    rooms = [len({o.values("location")[0] for o in insts}) for insts in by_object(shipped).values()]
    assert np.mean(rooms) > 3


def test_roles_present_and_multi_valued(shipped, schema):
    several = defaultdict(int)
    for o in shipped:
        d = o.as_dict()
        for r in schema.role_names:
            if r == "fullness":
                continue
            assert len(d.get(r, [])) >= 1, (r, o)
            if r not in MULTI:
                assert len(d[r]) == 1
        for r in MULTI:
            several[r] += len(d[r]) >= 2
            assert len(set(d[r])) == len(d[r])
    assert all(several[r] > 100 for r in MULTI), several


def test_fullness_only_for_containers(shipped):
    for o in shipped:
        container = o.values("class")[0] in W.CONTAINERS
        assert len(o.values("fullness")) == (1 if container else 0)


def test_bins_follow_the_percentile_rule(household, schema):
    objects, counts, _ = household.draw(0)
    shipped = W.load_observations()
    first = {o.object_id: o for o in reversed(shipped)}
    meta = W.load_metadata()
    for role in W.READING_ROLES:
        readings = np.repeat([o.readings[role] for o in objects], counts)
        raw = np.percentile(readings, [33, 66])                               # numpy linear interpolation
        # The last bits of a percentile depend on the CPU and numpy release; the shipped edges are
        # the percentile at 12 significant digits, so they match it to that precision, and the
        # schema holds exactly the shipped numbers (both are read from one decimal string).
        edges = tuple(meta["bin_edges"][role])
        assert np.allclose(raw, edges, rtol=1e-11, atol=0.0), (role, raw, edges)
        assert edges == schema.role(role).bins.edges
        assert all(len(repr(e).lstrip("0.").replace(".", "")) <= 12 for e in edges)
        values = schema.role(role).values
        for oid, obj in enumerate(objects):
            r = float(f"{obj.readings[role]:.12g}")                          # compared at 12 digits
            expect = values[0] if r < edges[0] else values[1] if r < edges[1] else values[2]
            assert first[str(oid)].values(role) == [expect] == [schema.role(role).bin(r)]
        share = np.bincount([values.index(o.values(role)[0]) for o in shipped], minlength=3) / len(shipped)
        assert np.all(np.abs(share - 1 / 3) < 0.03), (role, share)
    assert W.bin_index(1.0, (1.0, 2.0)) == 1 and W.bin_index(0.99, (1.0, 2.0)) == 0   # strict <
    assert W.bin_index(2.0, (1.0, 2.0)) == 2


def test_generate_is_deterministic_and_is_the_shipped_file(tmp_path):
    a = W.generate(0)
    assert a == W.generate(0)
    assert a != W.generate(1)
    assert a == W.load_observations()
    out = tmp_path / "h.jsonl"
    assert W.main(["--seed", "0", "--out", str(out)]) == 0
    assert out.read_bytes() == W.DATA_FILE.read_bytes()
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta == W.load_metadata()
    assert meta["generator_version"] == W.GENERATOR_VERSION and meta["seed"] == 0


def test_network_tables_are_distributions(household):
    w = household
    for name in ("p_class", "p_material", "p_transparency", "p_activity", "p_temperature",
                 "p_dampness", "p_cleanliness", "p_location"):
        assert np.allclose(getattr(w, name).sum(-1), 1.0), name
    assert np.allclose(w.p_room.sum(-1), 1.0)
    assert np.allclose(w.p_fullness[w.container].sum(-1), 1.0) and not w.p_fullness[~w.container].any()
    for name in ("p_color", "p_dimension", "p_physical_property", "p_shape"):
        p = getattr(w, name)
        assert np.all((p > 0) & (p < 1)), name
    # each class has a few plausible materials, not all of them
    assert np.all((w.p_material > 0.01).sum(1) <= 5)
    assert W.HouseholdWorld().p_location.tobytes() == w.p_location.tobytes()   # deterministic


def test_location_is_n_ary(household):
    """Location depends jointly on class, room and activity: class alone leaves much entropy."""
    w = household
    cup, kitchen = w.classes.index("cup"), w.values["room"].index("kitchen")
    stored, washing = W.ACTIVITIES.index("stored"), W.ACTIVITIES.index("being_washed")
    locs = w.values["location"]
    assert locs[int(np.argmax(w.p_location[cup, kitchen, washing]))] in ("in_sink", "in_dishwasher")
    assert w.p_location[cup, kitchen, stored, locs.index("in_sink")] < 0.01
    assert w.p_location[cup, kitchen, washing, locs.index("in_cabinet")] < 0.01


def test_reading_bins_match_sampling(household, schema):
    """The closed-form P(bin | class, material, size bin) agrees with sampled readings."""
    w, rng = household, np.random.default_rng(3)
    c = w.classes.index("cup")
    size_edges = schema.role("size").bins.edges
    p_size = w.reading_bins("size", size_edges)[c]
    for role in W.READING_ROLES:
        edges = schema.role(role).bins.edges
        table = w.reading_bins(role, edges)[c]
        if role == "size":
            model = p_size
        elif role == "price":
            model = np.einsum("m,mb->b", w.p_material[c], table)
        else:
            model = np.einsum("m,s,msb->b", w.p_material[c], p_size, table)
        n = 4000
        draws = [W.bin_index(w.sample_object(rng, c, size_edges).readings[role], edges) for _ in range(n)]
        emp = np.bincount(draws, minlength=3) / n
        assert np.allclose(model.sum(), 1.0)
        assert np.all(np.abs(emp - model) < 4 * np.sqrt(model * (1 - model) / n) + 1e-3), (role, emp, model)
