"""The latent-class reasoner (``lca``): it recovers a true mixture's posterior, keeps the predict
contract (multi-valued targets too), is deterministic per seed, saves and reloads as safetensors, and
refuses weights that are not probabilities."""

from __future__ import annotations

import numpy as np
import pytest

from linkkb.ontology import Dataset, ModelError, Observation, QueryBatch, Role, Schema
from linkkb.reasoners import create, load_model
from linkkb.reasoners.base import weights_bytes
from linkkb.reasoners.metrics import candidate_mask

SCHEMA = Schema([Role("class", ("cup", "sponge")), Role("material", ("glass", "foam", "metal")),
                 Role("room", ("kitchen", "bathroom")),
                 Role("color", ("red", "blue", "white", "green"), multi_valued=True)], name="mix2")
# two prototypes: a glass cup in the kitchen (white), a foam sponge in the bathroom (blue/green)
PI = np.array([0.6, 0.4])
THETA = {"class": [[0.9, 0.1], [0.15, 0.85]], "material": [[0.8, 0.05, 0.15], [0.05, 0.9, 0.05]],
         "room": [[0.85, 0.15], [0.2, 0.8]]}
PHI = np.array([[0.1, 0.05, 0.9, 0.05], [0.05, 0.7, 0.05, 0.6]])


def _draw(n: int, seed: int) -> Dataset:
    rng = np.random.default_rng(seed)
    obs = []
    for i in range(n):
        k = rng.choice(2, p=PI)
        pairs = [(r, SCHEMA.roles[SCHEMA.role_id(r)].values[rng.choice(len(p[k]), p=p[k])]) for r, p in THETA.items()]
        colors = np.flatnonzero(rng.random(4) < PHI[k])
        pairs += [("color", SCHEMA.roles[3].values[c]) for c in colors]
        obs.append(Observation.make(pairs, object_id=f"o{i}", instance_id=f"o{i}-0"))
    return Dataset.from_observations(SCHEMA, obs, name="mix2")


def _true_posterior(known: dict[str, str], target: str) -> np.ndarray:
    """p(target | known) of the true mixture (single-valued knowns only)."""
    w = PI.copy()
    for r, v in known.items():
        role = SCHEMA.roles[SCHEMA.role_id(r)]
        w = w * np.array(THETA[r])[:, role.values.index(v)]
    w = w / w.sum()
    return w @ np.array(THETA[target])


TRAIN, VALID = _draw(3000, 0), _draw(600, 1)
FAST = {"search": {"components": [1, 2, 4], "alpha": [0.5]}, "restarts": 2}


@pytest.fixture(scope="module")
def model():
    return create("lca", SCHEMA, **FAST).fit(TRAIN, VALID, seed=0)


def _q(known: list[tuple[str, str]], target: str) -> QueryBatch:
    ids = sorted(SCHEMA.value_id(r, v) for r, v in known)
    return QueryBatch.from_lists([ids], [SCHEMA.role_id(target)])


@pytest.mark.parametrize("known,target", [
    ({"class": "cup"}, "room"), ({"material": "foam"}, "class"), ({"room": "bathroom", "class": "cup"}, "material"),
    ({}, "material")])
def test_it_recovers_the_true_mixture_posterior(model, known, target):
    p = model.predict(_q(list(known.items()), target))[0]
    got = p[SCHEMA.role_slice(SCHEMA.role_id(target))]
    assert np.abs(got - _true_posterior(known, target)).max() < 0.05, (got, _true_posterior(known, target))


def test_validation_chooses_the_true_number_of_components_or_more(model):
    # one component is the independence model: the data are a two-prototype mixture
    assert model.fit_info["selected"]["components"] >= 2
    nll = {e["components"]: e["valid_nll"] for e in model.fit_info["search"]}
    assert nll[2] < nll[1]


def test_predict_contract_and_multi_valued_targets(model):
    q = QueryBatch.from_lists([[SCHEMA.value_id("color", "white")], [SCHEMA.value_id("class", "sponge")], []],
                              [SCHEMA.role_id("color")] * 2 + [SCHEMA.role_id("room")])
    p = model.predict(q)
    mask = candidate_mask(SCHEMA, q)
    assert np.allclose(p.sum(1), 1.0) and np.all(p[~mask] == 0.0)
    assert p[0, SCHEMA.value_id("color", "white")] == 0.0            # a known value is not a candidate
    # a sponge is blue or green, rarely white
    assert p[1, SCHEMA.value_id("color", "blue")] > 3 * p[1, SCHEMA.value_id("color", "white")]


def test_deterministic_per_seed_and_save_load(tmp_path, model):
    again = create("lca", SCHEMA, **FAST).fit(TRAIN, VALID, seed=0)
    assert weights_bytes(again) == weights_bytes(model)
    q = _q([("class", "cup")], "room")
    back = load_model(model.save(tmp_path / "m"))
    assert back.name == "lca" and np.array_equal(back.predict(q), model.predict(q))
    assert not list(tmp_path.rglob("*.pkl"))


def test_refuses_weights_that_are_not_probabilities(model):
    fresh = create("lca", SCHEMA)
    with pytest.raises(ValueError, match="non-finite or non-positive"):
        fresh.load_state({"pi": model.pi, "table": np.full_like(model.table, np.nan)})
    with pytest.raises(ValueError, match="do not fit"):
        fresh.load_state({"pi": model.pi, "table": model.table[:, :3]})
    with pytest.raises(ModelError, match="before predict"):
        fresh.predict(_q([], "room"))


def test_an_unknown_search_key_names_the_valid_ones():
    with pytest.raises(ModelError, match="valid: alpha, components"):
        create("lca", SCHEMA, search={"k": [2]})


def test_without_a_validation_split_it_holds_out_training_objects():
    m = create("lca", SCHEMA, **FAST).fit(TRAIN, None, seed=0)
    assert m.fit_info["valid_rows"] > 0 and m.fit_info["n_train"] + m.fit_info["valid_rows"] == len(TRAIN)


# ---- as the expert of a torch reasoner -----------------------------------------------------------
TINY_AE = {"d_model": 16, "n_heads": 2, "d_ff": 16, "max_steps": 4, "eval_steps": 2, "patience": 1, "ema": 0.0}


@pytest.fixture(scope="module")
def undertrained_ae():
    """Four steps of LINK-AE on mixture data: the experts must carry the answer."""
    return create("link-ae", SCHEMA, **TINY_AE, expert="lca+logreg").fit(TRAIN, VALID, seed=0)


def test_a_torch_reasoner_mixes_in_the_experts_with_the_weights_validation_chose(undertrained_ae):
    m = undertrained_ae
    log = m.fit_info["expert_search"]
    best = min(log, key=lambda e: e["valid_nll"])
    assert {e.name: w for e, w in m.experts} == {n: w for n, w in best["weights"].items() if w > 0}
    assert sum(w for _, w in m.experts) > 0 and log[0]["weights"] == {"lca": 0.0, "logreg": 0.0}
    q = _q([("class", "cup")], "room")
    alone = create("link-ae", SCHEMA, **TINY_AE, expert=False).fit(TRAIN, VALID, seed=0)
    assert alone.experts == [] and not any(k.startswith("expert.") for k in alone.state())
    total = sum(w for _, w in m.experts)
    mixed = (1 - total) * alone.predict(q) + sum(w * e.predict(q) for e, w in m.experts)
    assert np.allclose(m.predict(q), mixed)            # the same network, plus the experts


def test_the_experts_are_saved_and_answer_in_numpy_too(tmp_path, undertrained_ae):
    m = undertrained_ae
    path = m.save(tmp_path / "ae")
    q = QueryBatch.from_lists([[SCHEMA.value_id("class", "cup")], [], [SCHEMA.value_id("color", "blue")]],
                              [SCHEMA.role_id("room"), SCHEMA.role_id("material"), SCHEMA.role_id("class")])
    for answer_only in (False, True):
        back = load_model(path, answer_only=answer_only)
        assert [(e.name, w) for e, w in back.experts] == [(e.name, w) for e, w in m.experts]
        assert np.allclose(back.predict(q), m.predict(q), atol=1e-6)


def test_no_gain_on_validation_no_experts():
    from linkkb.reasoners.experts import fit_experts
    from linkkb.reasoners.metrics import missing_one

    q, true, _ = missing_one(VALID)
    exact = np.zeros((len(true), SCHEMA.n_values))
    exact[np.arange(len(true)), true] = 1.0              # a model that is always sure and right
    experts, log = fit_experts("lca", SCHEMA, TRAIN, VALID, q, true, exact, seed=0)
    assert experts == [] and log[0]["valid_nll"] == 0.0


@pytest.mark.parametrize("spec", ["gmm", "lca+lca", "lca,logreg"])
def test_an_unknown_expert_is_refused(spec):
    with pytest.raises(ModelError, match="expert must be 'lca', 'logreg', 'lca\\+logreg' or false"):
        create("link-ae", SCHEMA, expert=spec)


def test_expert_weights_that_do_not_add_up_are_refused(undertrained_ae):
    from linkkb.reasoners.experts import load_experts

    state = undertrained_ae.state()
    with pytest.raises(ValueError, match="sum to at most 1"):
        load_experts(SCHEMA, {**state, "expert.weights": np.array([0.9, 0.9])})


def test_the_experts_learn_from_a_bounded_sample_of_a_large_training_set(monkeypatch):
    from linkkb.reasoners import experts
    from linkkb.reasoners.metrics import missing_one

    monkeypatch.setattr(experts, "EXPERT_MAX_ROWS", 500)
    q, true, _ = missing_one(VALID)
    uniform = create("random", SCHEMA).fit(TRAIN).predict(q)        # a model the expert surely improves
    kept, _ = experts.fit_experts("lca", SCHEMA, TRAIN, VALID, q, true, uniform, seed=0)
    assert [e.fit_info["n_train"] for e, _ in kept] == [500]


def test_the_logreg_expert_trains_one_l2_with_the_expert_config():
    from linkkb.reasoners import experts
    from linkkb.reasoners.metrics import missing_one

    q, true, _ = missing_one(VALID)
    uniform = create("random", SCHEMA).fit(TRAIN).predict(q)
    kept, _ = experts.fit_experts("logreg", SCHEMA, TRAIN, VALID, q, true, uniform, seed=0)
    (model, _), = kept
    cfg = experts.EXPERT_CONFIG["logreg"]
    assert model.fit_info["selected"] == {} and model.fit_info["search"] == []      # no L2 search
    assert model.config["l2"] == cfg["l2"] and model.config["patience"] == cfg["patience"]
    assert create("logreg", SCHEMA).config["search"]["l2"]          # the logreg reasoner keeps its search
