"""Generated worlds (``linkkb.ontology.generators.family``) and the exact ``bayes`` posterior over them.

The posterior is checked against brute-force enumeration of the whole joint (every latent and every
true value of every role, label noise as an explicit channel) on tiny worlds, and against sampling.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from linkkb.ontology import QueryBatch, ReasonerError, Schema
from linkkb.ontology.generators.family import (DEV_SEEDS, TEST_SEEDS, Shape, draw_shape, family, family_seeds,
                                    generate_world, value_names, world_from_schema_name)
from linkkb.reasoners.bayes import Bayes

TINY = dict(n_classes=3, n_object_roles=4, n_situation_roles=3, n_subtypes=2, n_states=2, max_values=3,
            n_multi=1, n_interactions=2, objects_per_class=4, instances_per_object=4, noise=0.1, missing=0.1)


# ---- brute force ---------------------------------------------------------------------------------
def joint_tensor(w, keep=None):
    """The joint over (c, z, s, true value of every single-valued role..., subset of each multi role),
    built from the generative process alone (not from the group decomposition). ``keep``: only these
    role indices (with the parents of a kept child), the others summed out (each sums to 1)."""
    keep = set(range(len(w.roles))) if keep is None else set(keep)
    for i in list(keep):
        if w.roles[i].kind == "child":
            keep |= set(w.groups[w.roles[i].group].roles)
    singles = [i for i, r in enumerate(w.roles) if r.kind != "multi" and i in keep]
    multis = [i for i, r in enumerate(w.roles) if r.kind == "multi" and i in keep]
    subsets = {m: [s for n in range(1, w.roles[m].n_values + 1)
                   for s in itertools.combinations(range(w.roles[m].n_values), n)] for m in multis}
    nc, nz, ns = w.shape.n_classes, w.shape.n_subtypes, w.shape.n_states
    dims = [nc, nz, ns] + [w.roles[i].n_values for i in singles] + [len(subsets[m]) for m in multis]
    axis = {("role", r): 3 + j for j, r in enumerate(singles)}
    axis.update({("multi", m): 3 + len(singles) + j for j, m in enumerate(multis)})
    J = np.zeros(dims)
    for idx in itertools.product(*[range(d) for d in dims[:3]]):
        c, z, s = idx
        p = w.p_c[c] * w.p_z[c, z] * w.p_s[c, z, s]
        sub = np.full(dims[3:], p)
        for r in singles:
            spec = w.roles[r]
            shape = [1] * len(dims[3:])
            a = axis[("role", r)] - 3
            if spec.kind == "class":
                f = np.eye(nc)[c]
                shape[a] = nc
                sub = sub * f.reshape(shape)
                continue
            g = w.groups[spec.group]
            hub = (c, z) if spec.level == "object" else (c, s)
            h = c if spec.level == "object" else s
            if spec.kind in ("base", "parent"):
                f = w.table[r][hub]
                shape[a] = len(f)
                sub = sub * f.reshape(shape)
            else:      # child: depends on its parents' true values
                *parents, _ = g.roles
                t = w.table[r][h]                               # [x1, x2, v]
                if len(parents) == 1:
                    t = t[:, 0, :]
                axes = [axis[("role", p)] - 3 for p in parents] + [a]
                full = [1] * len(dims[3:])
                for ax, size in zip(axes, t.shape):
                    full[ax] = size
                order = np.argsort(axes)
                sub = sub * np.transpose(t, order).reshape(full)
        for m in multis:
            spec = w.roles[m]
            hub = (c, z) if spec.level == "object" else (c, s)
            p = w.table[m][hub]
            probs = np.array([np.prod([p[v] if v in sset else 1 - p[v] for v in range(len(p))])
                              for sset in subsets[m]])
            shape = [1] * len(dims[3:])
            shape[axis[("multi", m)] - 3] = len(probs)
            sub = sub * (probs / probs.sum()).reshape(shape)
        J[c, z, s] = sub
    return J, axis, subsets


def brute_force(w, known: dict[str, list[str]], target: str, small: bool = False) -> dict[str, float]:
    """P(target | known) by enumeration; ``small``: of the roles the query names only."""
    names = {r.name: i for i, r in enumerate(w.roles)}
    J, axis, subsets = joint_tensor(w, {names[r] for r in (*known, target)} if small else None)
    for role, vals in known.items():
        r = names[role]
        idx = [value_names(w.roles[r]).index(v) for v in vals]
        if w.roles[r].kind == "multi":
            f = np.array([all(i in s for i in idx) for s in subsets[r]], dtype=float)
            shape = [1] * J.ndim
            shape[axis[("multi", r)]] = len(f)
        else:
            (i,) = idx
            f = w.noise_matrix(r)[:, i]
            shape = [1] * J.ndim
            shape[axis[("role", r)]] = len(f)
        J = J * f.reshape(shape)
    t = names[target]
    out = {}
    for j, v in enumerate(value_names(w.roles[t])):
        if w.roles[t].kind == "multi":
            if v in known.get(target, []):
                continue
            f = np.array([j in s for s in subsets[t]], dtype=float)
            shape = [1] * J.ndim
            shape[axis[("multi", t)]] = len(f)
        else:
            f = w.noise_matrix(t)[:, j]
            shape = [1] * J.ndim
            shape[axis[("role", t)]] = len(f)
        out[v] = float((J * f.reshape(shape)).sum())
    total = sum(out.values())
    return {k: p / total for k, p in out.items()}


def ask(model: Bayes, schema: Schema, known: dict[str, list[str]], target: str) -> dict[str, float]:
    ids = sorted(schema.value_id(r, v) for r, vs in known.items() for v in vs)
    t = schema.role_id(target)
    p = model.predict(QueryBatch.from_lists([ids], [t]))[0]
    sl = schema.role_slice(t)
    return {schema.value_name(g)[1]: float(p[g]) for g in range(sl.start, sl.stop)
            if schema.value_name(g)[1] not in known.get(target, [])}


def random_known(w, rng, target: int) -> dict[str, list[str]]:
    known: dict[str, list[str]] = {}
    for i, r in enumerate(w.roles):
        if rng.random() < 0.5:
            continue
        names = value_names(r)
        if r.kind == "multi":
            known[r.name] = sorted(rng.choice(names, int(rng.integers(1, 3)), replace=False).tolist())
        elif i != target:
            known[r.name] = [names[int(rng.integers(len(names)))]]
    return known


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_bayes_matches_brute_force_enumeration(seed):
    w = generate_world(seed, **TINY)
    model = Bayes(w.schema)
    rng = np.random.default_rng(seed)
    kinds = set()
    for t, spec in enumerate(w.roles):          # every role as the target, random evidence
        for _ in range(2):
            known = random_known(w, rng, t)
            expect = brute_force(w, known, spec.name)
            got = ask(model, w.schema, known, spec.name)
            assert got.keys() == expect.keys()
            for v in expect:
                assert got[v] == pytest.approx(expect[v], abs=1e-9), (spec.name, known, v)
            kinds.add(spec.kind)
    assert {"class", "parent", "child"} <= kinds


def test_brute_force_covers_every_group_kind():
    kinds = {g.kind for seed in range(4) for g in generate_world(seed, **TINY).groups}
    assert kinds == {"class", "base", "multi", "sparse", "xor"}


def test_posterior_matches_sampling():
    """The exact marginals (no knowns) match the frequencies of a large sample from the generator."""
    w = generate_world(2, **{**TINY, "missing": 0.0})
    obs = w.sample(np.random.default_rng(5), n_objects_per_class=400)
    model = Bayes(w.schema)
    for role in ("class", "transparency", "cleanliness", "location"):
        vals = [v for o in obs for r, v in o.pairs if r == role]
        expect = ask(model, w.schema, {}, role)
        for v, p in expect.items():
            assert vals.count(v) / len(vals) == pytest.approx(p, abs=0.03), (role, v)
    # a conditional one: P(cleanliness | room, location) for the most common pair
    pairs = [(o.as_dict()["room"][0], o.as_dict()["location"][0], o.as_dict()["cleanliness"][0]) for o in obs]
    room, loc = max(set((a, b) for a, b, _ in pairs), key=lambda k: sum((a, b) == k for a, b, _ in pairs))
    sel = [c for a, b, c in pairs if (a, b) == (room, loc)]
    expect = ask(model, w.schema, {"room": [room], "location": [loc]}, "cleanliness")
    for v, p in expect.items():
        assert sel.count(v) / len(sel) == pytest.approx(p, abs=0.05)


def test_xor_interaction_is_invisible_to_pairs():
    """An xor child: each parent alone says little about it, both together say much (exactly)."""
    for seed in range(40):
        w = generate_world(seed, **{**TINY, "noise": 0.0})
        g = next((g for g in w.groups if g.kind == "xor" and len(g.roles) == 3 and not g.three_way), None)
        if g is not None:
            break
    assert g is not None
    model = Bayes(w.schema)
    p1, p2, child = (w.roles[i] for i in g.roles)
    a, b = value_names(p1)[0], value_names(p2)[0]
    one = ask(model, w.schema, {p1.name: [a]}, child.name)
    both = ask(model, w.schema, {p1.name: [a], p2.name: [b]}, child.name)
    assert max(both.values()) > 0.8
    assert max(one.values()) < 0.5 + 0.5 / len(one)


def test_family_shapes_are_varied_and_in_range():
    assert family_seeds("dev") == DEV_SEEDS == tuple(range(10))
    assert family_seeds("test") == TEST_SEEDS == tuple(range(100, 120))
    shapes = [draw_shape(s) for s in DEV_SEEDS + TEST_SEEDS]
    for s in shapes:
        assert 4 <= s.n_classes <= 40 and 2 <= s.objects_per_class <= 20
        assert 6 <= 1 + s.n_object_roles + s.n_situation_roles <= 24
        assert 3 <= s.instances_per_object <= 30 and 2 <= s.max_values <= 120
    assert len({s.n_classes for s in shapes}) > 8 and len({s.max_values for s in shapes}) > 8
    with pytest.raises(ValueError, match="dev"):
        family("tune")


def test_family_sizes():
    """Worlds hold 300-3000 situated instances of 30-300 objects (3-30 each), most near 1,000; three
    dev worlds are drawn in full, the others' expected sizes come from their shapes."""
    expected = [draw_shape(s).n_objects * draw_shape(s).instances_per_object for s in DEV_SEEDS + TEST_SEEDS]
    assert 250 <= min(expected) and max(expected) <= 3200 and 600 <= np.median(expected) <= 1400
    for w in family("dev")[:3]:
        objects, counts = np.unique([o.object_id for o in w.observations], return_counts=True)
        assert 30 <= len(objects) <= 300 and counts.min() >= 3 and counts.max() <= 30
        assert len(w.roles) == len(w.schema.roles) and 6 <= len(w.roles) <= 24
        assert 300 <= len(w.observations) <= 3000


def test_world_is_deterministic_and_shape_overridable():
    a, b = generate_world(4, n_classes=5), generate_world(4, n_classes=5)
    assert a.observations == b.observations and a.schema == b.schema
    assert a.shape.n_classes == 5 and a.schema.name == 'world-4 {"n_classes": 5}'
    assert world_from_schema_name(a.schema.name).observations == a.observations
    assert generate_world(4).schema.name == "world-4"
    with pytest.raises(ValueError, match="n_classes"):
        generate_world(4, n_clases=5)
    with pytest.raises(ValueError, match="n_classes"):
        Shape(n_classes=1)


def test_observations_are_noisy_and_incomplete():
    w = generate_world(0, **{**TINY, "missing": 0.3, "noise": 0.3, "objects_per_class": 10})
    lens = {len({r for r, _ in o.pairs if True}) for o in w.observations}
    assert min(lens) < len(w.roles)                        # some roles missing
    # label noise: an object-level role differs between instances of one object
    by_obj: dict[str, set] = {}
    for o in w.observations:
        by_obj.setdefault(o.object_id, set()).update(v for r, v in o.pairs if r == "material")
    assert any(len(v) > 1 for v in by_obj.values())


def test_split_is_by_object_and_dataset_is_named():
    w = generate_world(1, **TINY)
    tr, va, te = w.split(seed=3)
    assert tr.name == "world-1" and len(tr) + len(va) + len(te) == len(w.observations)
    assert not set(tr.object_ids) & set(te.object_ids)


def test_bayes_beats_class_only_on_a_family_world():
    from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
    from linkkb.reasoners.simple import CoOccur

    w = generate_world(6)
    tr, _, te = w.split(0)
    batch, true, _ = missing_one(te)
    mask = candidate_mask(w.schema, batch)
    p = Bayes(w.schema).predict(batch)
    assert np.allclose(p.sum(1), 1.0) and not (p[~mask] > 0).any()
    mrr = lambda s: float(np.mean(1 / realistic_rank(s, true, mask)))  # noqa: E731
    assert mrr(p) > mrr(CoOccur(w.schema).fit(tr).predict(batch)) + 0.03


def test_bayes_maps_an_inferred_schema_by_names():
    """Data read back under ``--schema infer`` (other value order) gets the same answer."""
    w = generate_world(3, **TINY)
    inferred = Schema.infer([o.pairs for o in w.observations[::-1]])
    a = Bayes(inferred, world={"seed": 3, **TINY})
    b = Bayes(w.schema)
    known = {"class": [value_names(w.roles[0])[1]]}
    for role in inferred.role_names:
        if role == "class":
            continue
        got, expect = ask(a, inferred, known, role), ask(b, w.schema, known, role)
        norm = sum(expect[v] for v in got)
        for v in got:
            assert got[v] == pytest.approx(expect[v] / norm, abs=1e-12)
    with pytest.raises(ReasonerError, match="world"):
        Bayes(inferred)
