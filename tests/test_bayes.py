"""The ``bayes`` reasoner: exact (against brute-force enumeration and sampling), the predict()
contract, order invariance, speed, and a clear win over class-only co-occurrence."""

from __future__ import annotations


import numpy as np
import pytest

from linkkb.ontology import Dataset, QueryBatch, ReasonerError, Schema, encode_query
from linkkb.ontology.generators import household as W
from linkkb.reasoners.bayes import Bayes
from linkkb.reasoners.simple import CoOccur
from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank, summarise


@pytest.fixture(scope="module")
def data(schema):
    return Dataset.from_observations(schema, W.load_observations(), name="household")


# ---- an independent brute force: the full joint over (c, m, s, a, r) and subset enumeration ----
def _subset_factor(p: np.ndarray, required: list[int]) -> np.ndarray:
    """P(required values all present | parents) for a non-empty Bernoulli set, by enumerating every
    subset. ``p`` has the values on its last axis."""
    n = p.shape[-1]
    subsets = ((np.arange(2 ** n)[:, None] >> np.arange(n)) & 1).astype(float)[1:]   # non-empty only
    flat = p.reshape(-1, n)
    prob = np.exp(subsets @ np.log(flat).T + (1 - subsets) @ np.log1p(-flat).T)       # (S, parents)
    keep = subsets[:, required].all(1) if required else np.ones(len(subsets), bool)
    return (prob[keep].sum(0) / prob.sum(0)).reshape(p.shape[:-1])


def _factor(w: W.HouseholdWorld, schema: Schema, role: str, vals: list[str]) -> np.ndarray:
    """The likelihood of the known values of one role, broadcast to axes (c, m, s, a, r)
    (class, material, size bin, activity, room)."""
    nc, nm, na, nr = w.nc, len(w.values["material"]), len(W.ACTIVITIES), len(w.values["room"])
    idx = [w.values[role].index(v) for v in vals]
    i = idx[0]
    if role == "class":
        return (np.arange(nc) == i).astype(float)[:, None, None, None, None]
    if role == "material":
        return (np.arange(nm) == i).astype(float)[None, :, None, None, None]
    if role == "room":
        return (np.arange(nr) == i).astype(float)[None, None, None, None, :]
    if role == "transparency":
        return w.p_transparency[:, i][None, :, None, None, None]
    if role in ("temperature", "fullness", "dampness", "cleanliness"):
        return getattr(w, f"p_{role}")[:, :, i][:, None, None, :, None]
    if role == "location":
        return w.p_location[:, :, :, i].transpose(0, 2, 1)[:, None, None, :, :]
    if role == "price":
        return w.reading_bins(role, schema.role(role).bins.edges)[..., i][:, :, None, None, None]
    if role == "weight":
        return w.reading_bins(role, schema.role(role).bins.edges)[..., i][:, :, :, None, None]
    if role == "size":
        return (np.arange(3) == i).astype(float)[None, None, :, None, None]
    if role in ("color", "physical_property"):
        return _subset_factor(getattr(w, f"p_{role}"), idx)[:, :, None, None, None]
    if role == "dimension":
        return _subset_factor(w.p_dimension, idx)[:, None, :, None, None]
    if role == "shape":
        return _subset_factor(w.p_shape, idx)[:, None, None, None, None]
    raise AssertionError(role)


def brute_force(w: W.HouseholdWorld, schema: Schema, known: dict[str, list[str]], target: str) -> dict[str, float]:
    p_size = w.reading_bins("size", schema.role("size").bins.edges)
    joint = (w.p_class[:, None, None, None, None] * w.p_material[:, :, None, None, None]
             * p_size[:, None, :, None, None] * w.p_activity[:, None, None, :, None]
             * w.p_room[:, None, None, :, :])
    for role, vals in known.items():
        if role != target:
            joint = joint * _factor(w, schema, role, vals)
    have = known.get(target, [])
    multi = schema.role(target).multi_valued
    scores = {}
    for v in schema.role(target).values:
        if v in have:
            continue
        scores[v] = float((joint * _factor(w, schema, target, (have + [v]) if multi else [v])).sum())
    total = sum(scores.values())
    return {v: s / total for v, s in scores.items()}


def _ask(bayes: Bayes, schema: Schema, known: dict[str, list[str]], target: str) -> dict[str, float]:
    ids, t = encode_query(schema, [(r, v) for r, vs in known.items() for v in vs], target)
    p = bayes.predict(QueryBatch.from_lists([ids], [t]))[0]
    sl = schema.role_slice(target)
    return {v: float(p[sl.start + j]) for j, v in enumerate(schema.role(target).values)}


QUERIES = [
    ({}, "location"),
    ({}, "color"),
    ({"class": ["cup"], "dampness": ["wet"]}, "location"),
    ({"location": ["in_sink"], "cleanliness": ["dirty"]}, "class"),
    ({"class": ["cup"], "color": ["white"], "physical_property": ["fragile"]}, "material"),
    ({"class": ["bottle"], "color": ["clear", "green"], "price": ["medium"]}, "color"),
    ({"material": ["plastic"], "room": ["bathroom"], "temperature": ["hot"]}, "physical_property"),
    ({"fullness": ["full"], "room": ["kitchen"]}, "class"),
    ({"class": ["pan"], "size": ["large"], "weight": ["heavy"], "dimension": ["wide"]}, "price"),
    ({"class": ["sponge"], "dimension": ["thick", "small"], "location": ["on_towel_rack"]}, "dampness"),
    ({"shape": ["hollow"], "transparency": ["transparent"], "temperature": ["cold"]}, "room"),
    ({"class": ["fork"], "shape": ["forked"], "cleanliness": ["dirty"]}, "shape"),
]


@pytest.mark.parametrize("known,target", QUERIES)
def test_matches_brute_force(bayes, schema, known, target):
    expect = brute_force(bayes.world, schema, known, target)
    got = _ask(bayes, schema, known, target)
    for v in schema.role(target).values:
        assert got[v] == pytest.approx(expect.get(v, 0.0), abs=1e-9), v
    assert sum(got.values()) == pytest.approx(1.0)


def test_matches_sampling(bayes, schema):
    """Monte-Carlo: instances of fresh cups that turn out wet, and where they are."""
    w, rng = bayes.world, np.random.default_rng(11)
    cup, wet = w.classes.index("cup"), w.values["dampness"].index("wet")
    locs = [d["location"] for d in (w.sample_instance(rng, cup) for _ in range(6000)) if d["dampness"] == wet]
    emp = np.bincount(locs, minlength=len(w.values["location"])) / len(locs)
    got = _ask(bayes, schema, {"class": ["cup"], "dampness": ["wet"]}, "location")
    model = np.array([got[v] for v in w.values["location"]])
    assert np.all(np.abs(emp - model) < 4 * np.sqrt(model * (1 - model) / len(locs)) + 0.01)


def test_contract_on_random_queries(bayes, schema, data):
    """Any subset of knowns (0 to all): zero outside the target's candidates, rows sum to one,
    invariant to the order of the knowns."""
    rng = np.random.default_rng(0)
    known, target = [], []
    for i in rng.choice(len(data), 300, replace=False):
        row = data.rows[i]
        k = rng.integers(0, len(row) + 1)
        pick = rng.permutation(row)[:k]
        t = int(schema.value_role[rng.choice(row)])
        if not schema.roles[t].multi_valued:
            pick = pick[schema.value_role[pick] != t]
        known.append(pick.tolist())
        target.append(t)
    batch = QueryBatch.from_lists(known, target)
    p = bayes.predict(batch)
    mask = candidate_mask(schema, batch)
    assert np.all(p[~mask] == 0.0)
    assert np.allclose(p.sum(1), 1.0)
    assert np.all(np.isfinite(p)) and np.all(p >= 0)
    shuffled = np.array([rng.permutation(r) for r in batch.known])              # PADs move too
    assert np.allclose(bayes.predict(QueryBatch(shuffled, batch.target)), p, atol=1e-12)


def test_missing_role_is_not_evidence(bayes, schema):
    """Knowing fullness rules out non-containers; not knowing it rules out nothing."""
    full = _ask(bayes, schema, {"fullness": ["half"]}, "class")
    assert all(full[c] < 1e-12 for c in schema.role("class").values if c not in W.CONTAINERS)
    prior = _ask(bayes, schema, {}, "class")
    assert all(v == pytest.approx(1 / 11) for v in prior.values())
    # fullness of a known container is a proper distribution
    assert sum(_ask(bayes, schema, {"class": ["cup"]}, "fullness").values()) == pytest.approx(1.0)


def test_rejects_other_schemas():
    other = Schema.infer([[("class", "cup"), ("color", "red")]])
    with pytest.raises(ReasonerError):
        Bayes(other)


def test_fit_is_trivial(bayes, data):
    train, _, _ = data.split(0)
    assert bayes.fit(train) is bayes
    assert Bayes.applies_to == ("household", "world-*", "warehouse*", "products-*") and Bayes.exact_joint and Bayes.name == "bayes"


def test_beats_class_only_on_missing_one(bayes, schema, data):
    """The ceiling is clearly above class-only co-occurrence where the n-ary evidence matters."""
    batch, true, row = missing_one(data)
    p = bayes.predict(batch)                              # the whole world: ~29k missing-one queries
    train, _, test = data.split(0)
    in_test = np.isin(data.instance_ids[row], test.instance_ids)
    sub = QueryBatch(batch.known[in_test], batch.target[in_test])
    mask = candidate_mask(schema, sub)
    rb = realistic_rank(p[in_test], true[in_test], mask)
    rc = realistic_rank(CoOccur(schema).fit(train).predict(sub), true[in_test], mask)
    assert summarise(rb)["mrr"] > summarise(rc)["mrr"] + 0.05
    for role, margin in (("location", 0.2), ("cleanliness", 0.08), ("dampness", 0.04), ("fullness", 0.03),
                         ("room", 0.1)):
        r = sub.target == schema.role_id(role)
        assert summarise(rb[r])["mrr"] > summarise(rc[r])["mrr"] + margin, role


def test_chunking_does_not_change_answers(bayes, data, monkeypatch):
    import linkkb.reasoners.bayes as module

    batch, _, _ = missing_one(data.subset(range(40)))
    whole = bayes.predict(batch)
    monkeypatch.setattr(module, "CHUNK", 7)
    assert np.allclose(bayes.predict(batch), whole, atol=1e-12)


@pytest.mark.parametrize("family", ["world", "products"])
def test_a_generated_worlds_posterior_is_the_same_in_any_chunks(family, monkeypatch):
    """The exact posteriors of both world families answer in chunks (``bayes_exact``): the chunk
    size changes no answer, in the caller's ids."""
    import linkkb.reasoners.bayes_exact as exact
    from linkkb.ontology.generators.family import generate_world
    from linkkb.ontology.generators.products import generate_products

    w = generate_world(3) if family == "world" else generate_products(3)
    batch, _, _ = missing_one(w.dataset().subset(range(30)))
    model = Bayes(w.schema)
    whole = model.predict(batch)
    monkeypatch.setattr(exact, "CHUNK", 7)
    assert len(batch) > 7 and np.allclose(model.predict(batch), whole, rtol=0, atol=1e-12)
    assert np.allclose(whole.sum(1), 1.0)


def test_registered():
    from linkkb.reasoners.registry import get_reasoner

    assert get_reasoner("bayes") is Bayes
