"""Each built-in reasoner is declared once, on its card (``reasoners/cards.py``): name, description,
numpy answerer and a typed config dataclass with its defaults in view (``reasoners/configs.py``).
The class, the registry's lazy declaration and the numpy answerer all read the card; every config,
given by a user or read back from a stored model's JSON, goes through one checked path that names
the nearest valid key."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from linkkb.ontology import Dataset, ModelError, Observation, Role, Schema
from linkkb.reasoners import cards
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.registry import Registry, create, get_answerer, get_reasoner

SCHEMA = Schema([Role("class", ("cup", "bowl")), Role("room", ("kitchen", "bath", "study"))], name="cfg-world")


def tiny_world(n: int = 60, seed: int = 0) -> Dataset:
    rng = np.random.default_rng(seed)
    obs = [Observation((("class", c), ("room", "kitchen" if c == "cup" and rng.random() < 0.8 else "bath")),
                       f"o{i // 2}", f"i{i}") for i, c in enumerate(rng.choice(["cup", "bowl"], n).tolist())]
    return Dataset.from_observations(SCHEMA, obs, name="cfg-world")


@pytest.mark.parametrize("card", [*cards.STATIC, *cards.TEMPORAL], ids=lambda c: c.name)
def test_the_class_the_registry_and_the_answerer_read_one_card(card):
    registry = Registry()
    registry.names()                                          # declared, nothing imported yet
    declared = registry._reasoners[card.name].description
    cls = get_reasoner(card.name)
    assert cls.card is card and (cls.name, cls.description) == (card.name, card.description) == (card.name, declared)
    answerer = get_answerer(card.name)
    assert (answerer is None) == (card.answerer == "")
    if answerer is not None:
        assert answerer.card is card and answerer.torch_class == card.target
    if card.config:
        assert cls.Config is card.config_class()
        assert set(cls.default_config()) == {f.name for f in dataclasses.fields(card.config_class())}
        json.dumps(cls.default_config())                      # JSON-serialisable, as model folders need


@pytest.mark.parametrize("name,config,message", [
    ("link-ar", {"d_modle": 64}, "unknown config key 'd_modle'; did you mean 'd_model'?"),
    ("logreg", {"label_smothing": 0.1}, "did you mean 'label_smoothing'?"),
    ("lca", {"components": 2.5}, "config 'components' must be int, not float 2.5"),
    ("link-ae", {"loss": 1}, "config 'loss' must be str, not int 1"),
    ("tucker-plus", {"combine_steps": "300"}, "config 'combine_steps' must be int"),
    ("cooccur", {"alpha": "1"}, "config 'alpha' must be float"),
    ("auto", {"fold": 3}, "did you mean 'folds'?"),
    ("auto", {"budget": "3"}, "config 'budget' must be float"),
])
def test_a_bad_config_is_one_line_naming_the_nearest_key(name, config, message):
    with pytest.raises(ModelError, match=message.replace("?", r"\?")):
        create(name, SCHEMA, **config)


def test_stored_model_json_loads_and_a_bad_stored_key_is_named(tmp_path):
    """A stored config.json loads whatever its key order and with keys an older version did not write
    (the defaults fill them); a key no reasoner knows is refused on both load paths, naming the nearest."""
    folder = create("logreg", SCHEMA, max_steps=40, eval_steps=20, search={}).fit(tiny_world(), seed=0).save(
        tmp_path / "m")
    meta = json.loads((folder / "config.json").read_text())
    meta["config"] = dict(reversed(list(meta["config"].items())))
    del meta["config"]["label_smoothing"]                     # as a folder written before the key existed
    (folder / "config.json").write_text(json.dumps(meta))
    for answer_only in (False, True):
        model = load_model(folder, SCHEMA, answer_only=answer_only)
        assert model.config.get("l2") == meta["config"]["l2"]
    assert load_model(folder, SCHEMA).config["label_smoothing"] == 0.0
    meta["config"]["patiance"] = 3
    (folder / "config.json").write_text(json.dumps(meta))
    for answer_only in (False, True):
        with pytest.raises(ModelError, match=r"logreg: unknown config key 'patiance'; did you mean 'patience'\?"):
            load_model(folder, SCHEMA, answer_only=answer_only)


def test_auto_config_default_candidates_are_its_candidates():
    from linkkb.reasoners import auto, configs

    assert configs.AutoConfig().candidates == ",".join(auto.CANDIDATES)
