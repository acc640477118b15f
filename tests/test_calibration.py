"""NLL and expected calibration error: the metrics by hand, and the harness reporting them (tables,
JSON with each query's probability of its true value), with bayes as the floor."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from linkkb.ontology.generators.family import generate_world
from linkkb.reasoners.evaluation import evaluate
from linkkb.reasoners.metrics import ece, nll, top1, true_probability


def test_nll_by_hand():
    assert nll(np.array([1.0, 0.5, 0.25])) == pytest.approx((0 + math.log(2) + math.log(4)) / 3)
    assert nll(np.array([0.0])) == pytest.approx(-math.log(1e-12))          # floored, finite
    assert math.isnan(nll(np.array([])))


def test_ece_by_hand():
    # bin 0.9-1.0: confidences 0.95, 0.95, accuracy 1/2 -> gap 0.45; bin 0.3: 0.3 vs 0 -> 0.3
    conf = np.array([0.95, 0.95, 0.3, 0.3])
    correct = np.array([True, False, False, False])
    assert ece(conf, correct) == pytest.approx(0.5 * 0.45 + 0.5 * 0.3)
    assert ece(np.array([0.7] * 10), np.array([True] * 7 + [False] * 3)) == pytest.approx(0.0)
    assert ece(np.array([1.0]), np.array([True])) == pytest.approx(0.0)       # 1.0 falls in the last bin


def test_top1_and_true_probability():
    probs = np.array([[0.2, 0.5, 0.3, 0.0], [0.0, 0.0, 0.4, 0.6]])
    cand = np.array([[True, True, True, False], [False, False, True, True]])
    conf, correct = top1(probs, np.array([1, 2]), cand)
    assert conf.tolist() == [0.5, 0.6] and correct.tolist() == [True, False]
    assert true_probability(probs, np.array([1, 2])).tolist() == [0.5, 0.4]


@pytest.fixture(scope="module")
def world_results():
    w = generate_world(6, objects_per_class=3, instances_per_object=6)
    return w, evaluate(["prior", "cooccur", "random", "bayes"], data=w.dataset(), task="missing-one,known-k",
                       samples_per_k=30, k_max=4, seeds=[0])


def test_bayes_is_the_nll_floor_on_a_world(world_results):
    _, res = world_results
    b = res.get("bayes").metric("missing-one", "nll")[0]
    for name in ("prior", "cooccur", "random"):
        assert res.get(name).metric("missing-one", "nll")[0] > b
    assert res.get("bayes").metric("missing-one", "ece")[0] < 0.1          # the exact posterior is calibrated


def test_tables_and_json_carry_nll_and_ece(world_results, tmp_path):
    _, res = world_results
    table = res.table("missing-one")
    assert "NLL" in table and "ECE" in table and "NLL/bayes" in table
    assert "NLL per target role" in res.report() and "known-k: NLL (nats) per k" in res.report()
    data = json.loads(res.write_json(tmp_path / "r.json").read_text())
    run = next(r for r in data["reasoners"] if r["name"] == "cooccur")["runs"][0]["tasks"]["missing-one"]
    assert {"nll", "ece", "mrr"} <= set(run["overall"])
    p = np.array(run["queries"]["p_true"])
    assert len(p) == run["overall"]["n"] and (p >= 0).all() and (p <= 1).all()
    assert float(np.mean(-np.log(np.maximum(p, 1e-12)))) == pytest.approx(run["overall"]["nll"])
    role = run["queries"]["target_role"][0]
    assert "nll" in run["per_role"][role]
    kk = next(r for r in data["reasoners"] if r["name"] == "cooccur")["runs"][0]["tasks"]["known-k"]
    assert "nll" in kk["per_k"]["2"]
