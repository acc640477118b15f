"""Baselines (cooccur, prior, random, tucker, tucker-plus) on a small synthetic world built here.

The world has a known structure, so each baseline's answer can be checked against what it should
learn: material and colour depend on the class, the room on class *and* dampness.
"""

from __future__ import annotations

import numpy as np
import pytest

from linkkb.ontology import Dataset, Observation, QueryBatch, Role, Schema
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank, summarise
from linkkb.reasoners.registry import create
from linkkb.reasoners.tucker import tail_mrr, train_triples

SCHEMA = Schema([
    Role("class", ("cup", "fork", "sponge", "pan")),
    Role("material", ("glass", "metal", "foam")),
    Role("color", ("red", "blue", "white", "black"), multi_valued=True),
    Role("dampness", ("dry", "wet")),
    Role("room", ("kitchen", "bathroom", "garage")),
], name="toy")

MATERIAL = {"cup": "glass", "fork": "metal", "sponge": "foam", "pan": "metal"}
COLORS = {"cup": ["red", "blue"], "fork": ["white", "black"], "sponge": ["red", "white"], "pan": ["black", "blue"]}
ROOM = {("cup", "dry"): "kitchen", ("cup", "wet"): "bathroom", ("fork", "dry"): "kitchen",
        ("fork", "wet"): "garage", ("sponge", "dry"): "garage", ("sponge", "wet"): "bathroom",
        ("pan", "dry"): "kitchen", ("pan", "wet"): "garage"}
FAST = {"d_e": 16, "d_r": 8, "input_dropout": 0.0, "hidden_dropout1": 0.0, "hidden_dropout2": 0.0,
        "lr": 0.01, "epochs": 300, "eval_steps": 10, "patience": 5}


def toy_world(n_objects: int = 80, per_object: int = 4, seed: int = 0) -> Dataset:
    """Objects with fixed class/material/colours, situated several times with random dampness; the
    room follows (class, dampness) 90% of the time."""
    rng = np.random.default_rng(seed)
    classes = list(MATERIAL)
    rooms = SCHEMA.role("room").values
    obs = []
    for o in range(n_objects):
        c = classes[o % len(classes)]
        colors = [COLORS[c][0]] + ([COLORS[c][1]] if rng.random() < 0.5 else [])
        for k in range(per_object):
            damp = "wet" if rng.random() < 0.5 else "dry"
            room = ROOM[c, damp] if rng.random() < 0.9 else rooms[rng.integers(3)]
            pairs = {"class": c, "material": MATERIAL[c], "color": colors, "dampness": damp, "room": room}
            obs.append(Observation.make(pairs, object_id=o, instance_id=f"{o}-{k}"))
    return Dataset.from_observations(SCHEMA, obs, name="toy")


@pytest.fixture(scope="module")
def splits():
    return toy_world().split(seed=0)


def _q(known: list[tuple[str, str]], target: str) -> tuple[list[int], int]:
    return sorted(SCHEMA.value_id(r, v) for r, v in known), SCHEMA.role_id(target)


def _mrr(model, ds: Dataset, role: str | None = None) -> float:
    batch, true, _ = missing_one(ds)
    if role is not None:
        keep = SCHEMA.value_role[true] == SCHEMA.role_id(role)
        batch, true = QueryBatch(batch.known[keep], batch.target[keep]), true[keep]
    probs = model.predict(batch)
    return summarise(realistic_rank(probs, true, candidate_mask(SCHEMA, batch)))["mrr"]


CONFIGS = {"prior": {}, "cooccur": {}, "random": {}, "tucker": FAST, "tucker-plus": FAST}


@pytest.fixture(scope="module")
def fitted(splits):
    train, valid, _ = splits
    return {name: create(name, SCHEMA, **cfg).fit(train, valid, seed=0) for name, cfg in CONFIGS.items()}


def _extra_queries() -> QueryBatch:
    """No knowns, class only, a multi-valued target with one of its values known, class as target."""
    qs = [([], SCHEMA.role_id("room")), _q([("class", "cup")], "room"),
          _q([("class", "cup"), ("color", "red")], "color"), _q([("material", "metal")], "class"),
          _q([("class", "sponge"), ("dampness", "wet")], "room")]
    return QueryBatch.from_lists([k for k, _ in qs], [t for _, t in qs])


@pytest.mark.parametrize("name", list(CONFIGS))
def test_predict_contract(fitted, splits, name):
    for batch in (missing_one(splits[2])[0], _extra_queries()):
        probs = fitted[name].predict(batch)
        mask = candidate_mask(SCHEMA, batch)
        assert probs.shape == (len(batch), SCHEMA.n_values)
        assert np.all(probs >= 0) and np.all(probs[~mask] == 0)
        np.testing.assert_allclose(probs.sum(1), 1.0, atol=1e-9)


def _counts(train: Dataset) -> tuple[dict, np.ndarray]:
    by_class: dict[int, np.ndarray] = {}
    marginal = np.zeros(SCHEMA.n_values)
    cls = SCHEMA.role_slice("class")
    for row in train.rows:
        marginal[row] += 1
        c = int(row[(row >= cls.start) & (row < cls.stop)][0])
        by_class.setdefault(c, np.zeros(SCHEMA.n_values))[row] += 1
    return by_class, marginal


@pytest.mark.parametrize("alpha", [0.0, 0.5])
def test_cooccur_is_the_counted_conditional(splits, alpha):
    train = splits[0]
    model = create("cooccur", SCHEMA, alpha=alpha).fit(train)
    by_class, marginal = _counts(train)
    cup = SCHEMA.value_id("class", "cup")
    batch = _extra_queries()
    probs = model.predict(batch)
    room = SCHEMA.role_slice("room")
    expect = by_class[cup][room] + alpha                     # query 1: {class: cup} -> room
    np.testing.assert_allclose(probs[1, room], expect / expect.sum())
    color = SCHEMA.role_slice("color")                       # query 2: red known, so not a candidate
    expect = by_class[cup][color] + alpha
    expect[SCHEMA.value_id("color", "red") - color.start] = 0
    np.testing.assert_allclose(probs[2, color], expect / expect.sum())
    cls = SCHEMA.role_slice("class")                         # query 3: class is the target -> marginal
    np.testing.assert_allclose(probs[3, cls], (marginal[cls] + alpha) / (marginal[cls] + alpha).sum())
    np.testing.assert_allclose(probs[0, room], (marginal[room] + alpha) / (marginal[room] + alpha).sum())


def test_prior_is_the_marginal_frequency(splits):
    train = splits[0]
    model = create("prior", SCHEMA, alpha=0.0).fit(train)
    _, marginal = _counts(train)
    probs = model.predict(_extra_queries())
    for i, role in enumerate(["room", "room"]):
        s = SCHEMA.role_slice(role)
        np.testing.assert_allclose(probs[i, s], marginal[s] / marginal[s].sum())


def test_random_is_uniform(fitted):
    probs = fitted["random"].predict(_extra_queries())
    np.testing.assert_allclose(probs[0, SCHEMA.role_slice("room")], 1 / 3)
    np.testing.assert_allclose(probs[2, SCHEMA.role_slice("color")][1:], 1 / 3)  # 3 colours left


def test_tucker_plus_learns_pairwise_dependencies(fitted, splits):
    test = splits[2]
    plus, prior, tucker = (_mrr(fitted[n], test) for n in ("tucker-plus", "prior", "tucker"))
    assert plus > prior + 0.15, (plus, prior)
    # the room depends on dampness, which plain TuckER and Co-Occur cannot see
    assert _mrr(fitted["tucker-plus"], test, "room") > _mrr(fitted["cooccur"], test, "room")
    assert _mrr(fitted["tucker-plus"], test, "dampness") > _mrr(fitted["prior"], test, "dampness")
    # plain TuckER uses the class: material and colour follow it
    assert _mrr(fitted["tucker"], test, "material") > _mrr(fitted["prior"], test, "material") + 0.1
    assert tucker > prior


@pytest.mark.parametrize("name", ["tucker", "tucker-plus"])
def test_training_is_deterministic_and_uses_valid(splits, fitted, name):
    train, valid, test = splits
    batch = missing_one(test)[0]
    again = create(name, SCHEMA, **FAST).fit(train, valid, seed=0)
    np.testing.assert_array_equal(again.predict(batch), fitted[name].predict(batch))
    info = again.fit_info
    assert 0 < info["best_valid_mrr"] <= 1 and 1 <= info["best_epoch"] <= info["epochs"]


@pytest.mark.parametrize("name", list(CONFIGS))
def test_save_load_roundtrip(fitted, splits, tmp_path, name):
    batch = missing_one(splits[2])[0]
    path = fitted[name].save(tmp_path / name)
    loaded = load_model(path, SCHEMA)
    assert type(loaded) is type(fitted[name]) and loaded.config == fitted[name].config
    np.testing.assert_array_equal(loaded.predict(batch), fitted[name].predict(batch))


def test_train_triples_on_a_toy_kg():
    """Relation r maps h to (h + r) mod 10: TuckER must recover held-out triples from the others."""
    triples = np.array([(h, r, (h + r) % 10) for h in range(10) for r in range(4)])
    rng = np.random.default_rng(0)
    held = rng.permutation(len(triples))[:4]
    train = np.delete(triples, held, axis=0)
    model = train_triples(train, n_entities=10, n_relations=4, valid=triples[held], seed=0, d_e=16, d_r=8,
                          input_dropout=0.0, hidden_dropout1=0.0, hidden_dropout2=0.0, lr=0.02,
                          max_epochs=300, eval_every=20, patience=5)
    assert tail_mrr(model, train) > 0.95
    assert 0 < model.fit_info["best_valid_mrr"] <= 1
    assert model.probabilities(np.array([4]), np.array([2])).argmax() == 6


def test_untrained_reasoner_says_so():
    from linkkb.ontology import ModelError

    for name in CONFIGS:
        if name == "random":
            continue
        with pytest.raises(ModelError, match="fit"):
            create(name, SCHEMA).predict(_extra_queries())


def test_tucker_plus_beats_tucker_where_other_roles_matter(fitted, splits):
    """The room follows (class, dampness): combining the pairwise relations (weighted product of
    experts) must beat class-only TuckER overall and on the room, and the paper's plain average is
    kept as an option."""
    test = splits[2]
    assert _mrr(fitted["tucker-plus"], test) > _mrr(fitted["tucker"], test)
    assert _mrr(fitted["tucker-plus"], test, "room") > _mrr(fitted["tucker"], test, "room") + 0.05
    train, valid, _ = splits
    avg = create("tucker-plus", SCHEMA, **FAST, combine="average").fit(train, valid, seed=0)
    assert avg.net.w is None and _mrr(avg, test) > _mrr(fitted["prior"], test)
