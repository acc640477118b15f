"""Calibration, ensembles and expert mixtures are wrappers composed around plain networks
(``reasoners/wrappers.py``); the torch base (``reasoners/torch_base.py``) holds the training alone.
A registered torch reasoner is the composition its config names, so composing the same layers by
hand gives the same model."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from linkkb.ontology import Dataset, Observation, QueryBatch, Role, Schema
from linkkb.reasoners.link_ar import LinkARNetwork
from linkkb.reasoners.logreg import LogRegNetwork
from linkkb.reasoners.registry import create
from linkkb.reasoners.wrappers import Calibrated, Ensemble, Mixture

SCHEMA = Schema([Role("class", ("cup", "bowl", "plate")), Role("material", ("glass", "metal", "wood")),
                 Role("room", ("kitchen", "bath", "study"))], name="wrap-world")
NET = {"max_steps": 60, "eval_steps": 20, "patience": 2, "threads": 1, "d_model": 16, "n_heads": 2, "d_ff": 16}


def world(n: int, seed: int) -> Dataset:
    rng = np.random.default_rng(seed)
    obs = []
    for i in range(n):
        c = int(rng.integers(3))
        m = c if rng.random() < 0.8 else int(rng.integers(3))
        r = (c + m) % 3 if rng.random() < 0.8 else int(rng.integers(3))
        pairs = (("class", SCHEMA.role("class").values[c]), ("material", SCHEMA.role("material").values[m]),
                 ("room", SCHEMA.role("room").values[r]))
        obs.append(Observation(pairs, f"o{seed}-{i // 3}", f"i{seed}-{i}"))
    return Dataset.from_observations(SCHEMA, obs, name="wrap-world")


TRAIN, VALID = world(150, 0), world(45, 1)


def queries() -> QueryBatch:
    v = lambda pair: SCHEMA.value_id(*pair.split("="))                                   # noqa: E731
    rows = [([], "room"), (["class=cup"], "room"), (["class=bowl", "material=metal"], "room"), ([], "class"),
            (["room=bath"], "class"), (["material=glass"], "class")]
    return QueryBatch.from_lists([[v(p) for p in known] for known, _ in rows], [SCHEMA.role_id(t) for _, t in rows])


def test_the_registered_reasoner_is_its_layers_composed_by_hand():
    config = {**NET, "ensemble": 2, "expert": "lca", "calibrate": "role"}
    registered = create("link-ar", SCHEMA, **config).fit(TRAIN, VALID, seed=3)
    nets = [LinkARNetwork(SCHEMA, **{**registered.default_config(), **config}) for _ in range(2)]
    by_hand = Mixture(Calibrated(Ensemble(nets), "role"), "lca").fit(TRAIN, VALID, seed=3)
    q = queries()
    np.testing.assert_array_equal(by_hand.predict(q), registered.predict(q))
    assert set(by_hand.state()) == set(registered.state())
    assert {k.split(".")[0] for k in registered.state()} >= {"net", "member1", "temperature"}
    assert registered.members[0] is registered.net and len(registered.members) == 2


def test_each_layer_adds_only_its_own_part():
    network = LogRegNetwork(SCHEMA, **{**create("logreg", SCHEMA).config, "search": {}, "max_steps": 60,
                                       "eval_steps": 20})
    plain = network.fit(TRAIN, VALID, seed=0)
    q = queries()
    p = plain.predict(q)                                     # the network alone: softmax of its logits
    np.testing.assert_allclose(p.sum(1), 1.0, rtol=1e-12)
    off = Calibrated(plain, False)
    np.testing.assert_array_equal(off.predict(q), p)         # no calibration: T = 1, the same answers
    assert set(off.state()) == set(plain.state()) | {"temperature"}
    mixed = Mixture(off, False)
    np.testing.assert_array_equal(mixed.predict(q), p)       # no experts named: the inner answers
    assert set(mixed.state()) == set(off.state())


@pytest.mark.parametrize("bad", [{"calibrate": "per-role"}, {"expert": "lca+bayes"}])
def test_a_bad_layer_setting_is_refused_before_training(bad):
    from linkkb.ontology import ModelError

    with pytest.raises(ModelError, match="link-ae: (calibrate|expert) must be"):
        create("link-ae", SCHEMA, **bad)


def test_the_torch_base_knows_no_calibration_experts_or_ensembles():
    source = (Path(__file__).resolve().parents[1] / "reasoners" / "torch_base.py").read_text()
    names = {a.name for node in ast.walk(ast.parse(source)) if isinstance(node, ast.ImportFrom)
             for a in node.names} | {node.module or "" for node in ast.walk(ast.parse(source))
                                     if isinstance(node, ast.ImportFrom)}
    assert not names & {"experts", "wrappers", "fit_temperature", "fit_role_temperatures", "mix", "fit_experts"}
