"""The shared torch training pieces: seeding, schedule, successive halving, calibration, logreg."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch  # a hard dependency of linkkb: never skipped

from linkkb.ontology import QueryBatch
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.metrics import candidate_mask, missing_one, quick_mrr
from linkkb.reasoners.registry import create
from linkkb.reasoners.training import (Schedule, fit_role_temperatures, fit_temperature, new_run,
                                       seeded, successive_halving, train)
from loglin import loglin_schema, loglin_world

SCHEMA = loglin_schema(3)  # tests/loglin.py: class decides material; dampness and class shift the room

TRAIN, VALID, TEST = (loglin_world(SCHEMA, n, seed) for n, seed in ((60, 0), (15, 1), (15, 2)))
LOGREG = {"epochs": 100, "eval_steps": 5, "patience": 8, "lr": 0.05, "search": {"l2": [1e-5, 1e-2]}, "first_rung": 20}


def test_seeded_restores_the_global_rng_and_threads():
    torch.manual_seed(123)
    before, threads = torch.get_rng_state(), torch.get_num_threads()
    with seeded(7, threads=1) as rng:
        a = torch.rand(3)
        rng.random()
    assert torch.equal(torch.get_rng_state(), before) and torch.get_num_threads() == threads
    with seeded(7, threads=1):
        assert torch.equal(torch.rand(3), a)


@pytest.mark.parametrize("name", ["logreg", "link-ae", "tucker-plus"])
def test_fit_is_deterministic_and_leaves_global_rng_alone(name):
    cfg = {"logreg": LOGREG, "link-ae": {"d_model": 16, "n_heads": 2, "d_ff": 16, "epochs": 3},
           "tucker-plus": {"d_e": 8, "d_r": 4, "epochs": 20}}[name]
    q = missing_one(TEST)[0]
    torch.manual_seed(0)
    state = torch.get_rng_state()
    p1 = create(name, SCHEMA, **cfg).fit(TRAIN, VALID, seed=5).predict(q)
    assert torch.equal(torch.get_rng_state(), state)          # fitting did not consume the caller's stream
    torch.rand(100)                                            # a different global state must not matter
    p2 = create(name, SCHEMA, **cfg).fit(TRAIN, VALID, seed=5).predict(q)
    assert np.array_equal(p1, p2)
    p3 = create(name, SCHEMA, **cfg).fit(TRAIN, VALID, seed=6).predict(q)
    assert not np.array_equal(p1, p3)


def test_schedule_gives_small_data_more_epochs():
    small = Schedule.for_data(3, max_steps=3000, eval_steps=100, patience=5)
    large = Schedule.for_data(300, max_steps=3000, eval_steps=100, patience=5)
    assert small.max_steps == large.max_steps == 3000
    assert small.max_steps // 3 == 1000 and large.max_steps // 300 == 10      # epochs
    assert small.eval_steps == 102 and large.eval_steps == 300                 # whole epochs, >= 100 steps


def _quadratic_runs(targets: list[float]):
    """Runs that fit one scalar to a target by SGD; the validation score is -|w - 1|."""
    def start(cand):
        net = torch.nn.Linear(1, 1, bias=False)
        torch.nn.init.zeros_(net.weight)
        run = new_run(net, lr=cand["lr"], weight_decay=0.0, ema=0.0)
        run.batches = lambda rng: [cand["target"]]
        run.loss = lambda m, t: (m.weight[0, 0] - t) ** 2
        return run, Schedule(max_steps=400, eval_steps=10, patience=3)

    def step(run, sched, until):
        return train(run, run.batches, run.loss, lambda m: -abs(float(m.weight.detach()[0, 0]) - 1.0),
                     np.random.default_rng(0), sched, until_step=until)
    return start, step


def test_successive_halving_keeps_the_best_candidate():
    cands = [{"target": t, "lr": 0.05} for t in (0.2, 1.0, -2.0, 0.5)]
    start, step = _quadratic_runs([c["target"] for c in cands])
    win, run, log = successive_halving(cands, start, step, first_rung=20)
    assert win == 1
    assert abs(float(run.model.weight.detach()[0, 0]) - 1.0) < 0.05
    assert sum(1 for row in log if row["rung"] == 20) == 4 and sum(1 for row in log if row["rung"] == 40) == 2
    assert run.done and run.result.stopped in ("patience", "max_steps")


def test_early_stopping_restores_the_best_weights():
    start, step = _quadratic_runs([])
    run, sched = start({"target": 3.0, "lr": 0.05})      # passes w = 1 on its way to 3
    step(run, sched, None)
    assert run.result.stopped == "patience"
    assert abs(float(run.model.weight.detach()[0, 0]) - 1.0) < 0.15
    assert run.result.best_step < run.result.steps


def test_fit_temperature_recovers_a_known_temperature():
    g = torch.Generator().manual_seed(0)
    z = torch.randn(4000, 5, generator=g) * 2.0
    true = torch.multinomial(torch.softmax(z / 2.5, 1), 1, generator=g)[:, 0]   # the data are softer
    t, nll_t, nll_1 = fit_temperature(z, torch.ones_like(z, dtype=torch.bool), true)
    assert abs(t - 2.5) < 0.25 and nll_t < nll_1


def test_role_temperatures_are_per_role():
    g = torch.Generator().manual_seed(1)
    z = torch.randn(2000, 4, generator=g) * 2.0
    role = torch.tensor([0, 1]).repeat(1000)
    soft = torch.where(role[:, None] == 0, z / 3.0, z * 2.0)                    # role 0 softer, role 1 sharper
    true = torch.multinomial(torch.softmax(soft, 1), 1, generator=g)[:, 0]
    temps, nll_t, nll_1 = fit_role_temperatures(z, torch.ones_like(z, dtype=torch.bool), true, role, 3)
    assert temps[0] > 2.0 and temps[1] < 0.8 and nll_t < nll_1


def test_logreg_learns_a_loglinear_world_and_chooses_l2():
    m = create("logreg", SCHEMA, **LOGREG).fit(TRAIN, VALID, seed=0)
    assert m.fit_info["selected"]["l2"] in (1e-5, 1e-2) and len(m.fit_info["search"]) >= 3
    q, true, _ = missing_one(TEST)
    p = m.predict(q)
    np.testing.assert_allclose(p.sum(1), 1.0, atol=1e-9)
    assert np.all(p[~candidate_mask(SCHEMA, q)] == 0)
    assert quick_mrr(p, SCHEMA, q, true) > quick_mrr(create("cooccur", SCHEMA).fit(TRAIN).predict(q), SCHEMA, q, true)
    # the room rises with wet dampness: the additive evidence is learnt
    bath = SCHEMA.value_id("room", "bathroom")
    wet = QueryBatch.from_lists([[SCHEMA.value_id("class", "cup"), SCHEMA.value_id("dampness", "wet")]], [3])
    dry = QueryBatch.from_lists([[SCHEMA.value_id("class", "cup"), SCHEMA.value_id("dampness", "dry")]], [3])
    assert m.predict(wet)[0, bath] > m.predict(dry)[0, bath] + 0.15


def test_logreg_save_load(tmp_path):
    m = create("logreg", SCHEMA, **LOGREG).fit(TRAIN, VALID, seed=0)
    loaded = load_model(m.save(tmp_path / "lr"), SCHEMA)
    q = missing_one(TEST)[0]
    assert np.array_equal(loaded.predict(q), m.predict(q))
    assert np.array_equal(loaded.temperature, m.temperature)


def test_calibration_lowers_validation_nll():
    m = create("logreg", SCHEMA, **LOGREG).fit(TRAIN, VALID, seed=0)
    assert m.fit_info["valid_nll"] <= m.fit_info["valid_nll_t1"] + 1e-12
    off = create("logreg", SCHEMA, **{**LOGREG, "calibrate": False}).fit(TRAIN, VALID, seed=0)
    assert np.all(off.temperature == 1.0)


def test_unknown_search_key_is_refused():
    from linkkb.ontology import ModelError

    with pytest.raises(ModelError, match="search"):
        create("logreg", SCHEMA, search={"l3": [1.0]})


def test_role_temperatures_shrink_toward_the_global_one_with_few_validation_objects():
    g = torch.Generator().manual_seed(1)
    z = torch.randn(2000, 4, generator=g) * 2.0
    role = torch.tensor([0, 1]).repeat(1000)
    soft = torch.where(role[:, None] == 0, z / 3.0, z * 2.0)
    true = torch.multinomial(torch.softmax(soft, 1), 1, generator=g)[:, 0]
    own, _, _ = fit_role_temperatures(z, torch.ones_like(z, dtype=torch.bool), true, role, 3)
    t_all, _, _ = fit_temperature(z, torch.ones_like(z, dtype=torch.bool), true)
    few, _, _ = fit_role_temperatures(z, torch.ones_like(z, dtype=torch.bool), true, role, 3, n_objects=2)
    many, _, _ = fit_role_temperatures(z, torch.ones_like(z, dtype=torch.bool), true, role, 3, n_objects=10_000)
    for r in (0, 1):                      # in log space, between the role's own T and the global T
        lo, hi = sorted((math.log(own[r]), math.log(t_all)))
        assert lo - 1e-9 <= math.log(few[r]) <= hi + 1e-9
        assert abs(math.log(few[r]) - math.log(t_all)) < abs(math.log(own[r]) - math.log(t_all))
    np.testing.assert_allclose(many[:2], own[:2], rtol=2e-3)
