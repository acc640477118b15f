"""``auto``: the choice among candidate reasoners made on the data's own validation objects."""

from __future__ import annotations

import numpy as np
import pytest

from linkkb.ontology import ModelError
from linkkb.ontology.generators.products import generate_products
from linkkb.reasoners import blend
from linkkb.reasoners.auto import Auto
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.metrics import missing_one

SMALL_NET = {"d_model": 16, "d_ff": 32, "n_heads": 2, "max_steps": 60, "search": {}}


@pytest.fixture(scope="module")
def world():
    return generate_products(3, n_products=40, instances_per_product=4)


def test_em_weights_find_the_better_expert():
    rng = np.random.default_rng(0)
    good = rng.uniform(0.5, 0.9, 400)
    bad = rng.uniform(0.01, 0.2, 400)
    w = blend.em_weights(np.stack([bad, good], axis=1))
    assert w[1] > 0.9 and np.isclose(w.sum(), 1.0)
    roles = np.r_[np.zeros(200, int), np.ones(200, int)]
    p = np.stack([np.r_[good[:200], bad[200:]], np.r_[bad[:200], good[200:]]], axis=1)
    rw = blend.role_weights(p, roles, 2)
    assert rw[0, 0] > 0.7 and rw[1, 1] > 0.7                 # each role its own expert


def test_auto_chooses_on_validation_and_round_trips(world, tmp_path):
    train, valid, test = world.split(0)
    model = Auto(world.schema, candidates="lca,logreg,link-ar", overrides={"link-ar": SMALL_NET}).fit(train, valid)
    info = model.fit_info
    assert set(info["validation"]) == {"lca", "logreg", "link-ar", "blend"}
    rows = info["validation"]
    best = max(r["mrr"] for r in rows.values())
    assert rows[info["choice"]]["mrr"] >= best - model.config["tolerance"]
    batch, _, _ = missing_one(test)
    p = model.predict(batch)
    assert np.allclose(p.sum(1), 1.0) and p.min() >= 0
    np.testing.assert_allclose(model.weights.sum(1), 1.0)
    model.save(tmp_path / "m")
    again = load_model(tmp_path / "m")
    np.testing.assert_allclose(again.predict(batch), p, rtol=1e-6, atol=1e-9)
    assert again.config["members"] == model.config["members"]


def test_folds_validate_every_object_once_and_round_trip(world, tmp_path):
    from linkkb.models.fitting import fit

    train, valid, test = world.split(0)
    data = world.dataset().subset(np.flatnonzero(~np.isin(world.dataset().object_ids, test.object_ids)))
    model, info = fit("auto", data, seed=1, candidates="lca,logreg", folds=3)
    pooled, _, _ = missing_one(data)
    assert model.fit_info["folds"] == 3 and model.fit_info["valid_queries"] == len(pooled)   # every object once
    # the summary quotes the out-of-fold MRR over all of them, not the validation split the folds trained on
    assert info["folds"] == 3 and info["valid"] == len(data) and info["valid_queries"] == len(pooled)
    assert info["valid_mrr"] == model.fit_info["validation"][model.fit_info["choice"]]["mrr"]
    assert len(model.members) % 3 == 0 and len(model.members) >= 3                          # 3 fold models each
    assert len({id(m) for m in model.members}) == len(model.members)
    batch, _, _ = missing_one(test)
    p = model.predict(batch)
    assert np.allclose(p.sum(1), 1.0) and p.min() >= 0
    model.save(tmp_path / "m")
    np.testing.assert_allclose(load_model(tmp_path / "m").predict(batch), p, rtol=1e-6, atol=1e-9)


def test_budget_skips_the_expensive_candidates(world):
    train, valid, _ = world.split(0)
    model = Auto(world.schema, candidates="lca,logreg,link-ar,link-ae", budget=0.01,
                 overrides={"link-ar": SMALL_NET, "link-ae": SMALL_NET}).fit(train, valid)
    assert "link-ae" in model.fit_info["skipped"] and "link-ae" not in model.fit_info["validation"]
    assert "time budget" in model.fit_info["skipped"]["link-ae"]


def test_tampered_weights_are_refused(world, tmp_path):
    from safetensors.numpy import load_file, save_file

    train, valid, _ = world.split(0)
    Auto(world.schema, candidates="lca,logreg").fit(train, valid).save(tmp_path / "m")
    tensors = load_file(str(tmp_path / "m" / "weights.safetensors"))
    tensors["auto.weights"] = tensors["auto.weights"] * 3.0
    save_file(tensors, str(tmp_path / "m" / "weights.safetensors"))
    with pytest.raises(Exception, match="weights"):
        load_model(tmp_path / "m")


@pytest.mark.parametrize("config, message", [({"candidates": "link-ae,glass"}, "candidates"),
                                              ({"budget": -1}, "budget"), ({"overrides": {"cup": {}}}, "overrides"),
                                              ({"folds": -1}, "folds"), ({"folds": 2.5}, "folds")])
def test_bad_config_is_one_clear_error(world, config, message):
    with pytest.raises(ModelError, match=message):
        Auto(world.schema, **config)


def test_plain_train_keeps_auto_and_plain_ask_uses_it(world, tmp_path, capsys):
    from linkkb.app.cli import main
    from linkkb.world_files import write_world_files

    files = write_world_files(world, tmp_path / "files", formats=("jsonl",))
    kb = str(tmp_path / "kb")
    assert main(["import", files["jsonl"].as_posix(), "--kb", kb, "--schema", str(files["schema"])]) == 0
    assert main(["train", "--kb", kb, "--set", "candidates=lca,logreg", "--no-progress"]) == 0
    assert (tmp_path / "kb" / "models" / "auto" / "weights.safetensors").exists()
    capsys.readouterr()
    assert main(["ask", "class=cup", "--target", "room", "--kb", kb, "--json"]) == 0
    out = capsys.readouterr()
    assert "auto" in out.out + out.err and "training" not in out.err


def test_the_default_folds_cross_validate_a_small_kb_only():
    from linkkb.reasoners.auto import SMALL_FOLDS, SMALL_KB, fold_count

    small = generate_products(3, n_products=SMALL_KB // 2, instances_per_product=2).dataset()
    big = generate_products(3, n_products=SMALL_KB + 10, instances_per_product=2).dataset()
    for data, want in ((small, SMALL_FOLDS), (big, 1)):
        train, valid, _ = data.split(0, (0.8, 0.2, 0.0))
        assert fold_count(0, train, valid) == want
        assert fold_count(2, train, valid) == 2            # a number given is kept
