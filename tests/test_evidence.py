"""Soft evidence of both kinds (Jeffrey beliefs, virtual-evidence likelihoods) and the one chain rule.

Against: exact enumeration of the household world's network for ``bayes``; the hard answers of a
learned reasoner mixed by hand; refusal of bad weights."""

from __future__ import annotations

import math

import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.ontology import Dataset, Query, QueryBatch, QueryError
from linkkb.ontology.generators import household as W
from linkkb.ontology.evidence import BELIEF, LIKELIHOOD, belief, likelihood
from linkkb.reasoners.chain import chain_joint, checked_predict

from test_bayes import _factor  # the independent per-role factors of the household network


@pytest.fixture(scope="module")
def kb(schema):
    return KnowledgeBase(schema)          # empty: reasoner objects are passed in


def enumerate_answer(schema, known: dict, soft: dict, target: str) -> dict[str, float]:
    """P(target | hard knowns, virtual evidence) by summing the network's full joint over
    (class, material, size bin, activity, room); a likelihood L on role R multiplies the joint by
    sum_v L(v) P(R = v | parents), which is exactly what observing a virtual child of R does."""
    w = W.HouseholdWorld(0, schema)
    p_size = w.reading_bins("size", schema.role("size").bins.edges)
    joint = (w.p_class[:, None, None, None, None] * w.p_material[:, :, None, None, None]
             * p_size[:, None, :, None, None] * w.p_activity[:, None, None, :, None]
             * w.p_room[:, None, None, :, :])
    for role, v in known.items():
        joint = joint * _factor(w, schema, role, [v])
    for role, lik in soft.items():
        joint = joint * sum(L * _factor(w, schema, role, [v]) for v, L in lik.items())
    scores = {v: float((joint * _factor(w, schema, target, [v])).sum()) for v in schema.role(target).values}
    total = sum(scores.values())
    return {v: s / total for v, s in scores.items()}


VIRTUAL_CASES = [
    ({"location": "in_sink"}, {"class": {"cup": 0.6, "bowl": 0.3, "sponge": 0.1}}, "material"),
    ({"class": "cup"}, {"dampness": {"wet": 0.9, "dry": 0.2}}, "location"),
    ({}, {"material": {"glass": 1.0, "plastic": 0.5}, "cleanliness": {"dirty": 0.8, "clean": 0.1}}, "room"),
    ({"room": "kitchen"}, {"class": {"cup": 1.0, "bowl": 1.0}}, "fullness"),     # a category: indicator
]


@pytest.mark.parametrize("known,soft,target", VIRTUAL_CASES)
def test_virtual_evidence_matches_exact_enumeration_for_bayes(kb, bayes, schema, known, soft, target):
    q = {**known, **{r: likelihood(l) for r, l in soft.items()}}
    got = kb.ask(q, target=target, reasoner=bayes)
    want = enumerate_answer(schema, known, soft, target)
    for v, p in want.items():
        assert got[v] == pytest.approx(p, abs=1e-9), v
    assert float(got.probs.sum()) == pytest.approx(1.0)


def test_virtual_evidence_differs_from_jeffrey_when_context_disagrees(kb, bayes, schema):
    """A detector unsure between cup and sponge, seen on a wet spot in the sink: the context moves the
    class posterior, so virtual evidence and a belief with the same numbers give different answers."""
    lik = {"cup": 0.5, "sponge": 0.5}
    virt = kb.ask({"dampness": "wet", "class": likelihood(lik)}, target="material", reasoner=bayes)
    jeff = kb.ask({"dampness": "wet", "class": belief(lik)}, target="material", reasoner=bayes)
    want = enumerate_answer(schema, {"dampness": "wet"}, {"class": lik}, "material")
    assert virt["foam"] == pytest.approx(want["foam"], abs=1e-9)
    assert abs(virt["foam"] - jeff["foam"]) > 1e-3


def test_jeffrey_belief_matches_enumeration_for_bayes(kb, bayes, schema):
    q = {"class": "cup", "dampness": belief({"wet": 0.7, "dry": 0.3})}
    got = kb.ask(q, target="location", reasoner=bayes)
    wet = enumerate_answer(schema, {"class": "cup", "dampness": "wet"}, {}, "location")
    dry = enumerate_answer(schema, {"class": "cup", "dampness": "dry"}, {}, "location")
    for v in wet:
        assert got[v] == pytest.approx(0.7 * wet[v] + 0.3 * dry[v], abs=1e-9)


def test_plain_dict_is_a_belief_and_kinds_are_named():
    q = Query.make({"material": {"glass": 3, "plastic": 1}}, "room")
    assert q.known[0][1].kind == BELIEF and dict(q.known[0][1]) == {"glass": 0.75, "plastic": 0.25}
    q = Query.make({"material": likelihood({"glass": 3, "plastic": 1})}, "room")
    assert q.known[0][1].kind == LIKELIHOOD and q.virtual
    with pytest.raises(QueryError, match="virtual evidence"):
        q.alternatives()


@pytest.fixture(scope="module")
def learned(schema):
    """A small LINK-AR (learned, non-trivial context use); accuracy is not the point here."""
    from linkkb.reasoners.link_ar import LinkAR

    data = Dataset.from_observations(schema, W.load_observations()[:120], name="household")
    return LinkAR(schema, d_model=16, n_heads=2, d_ff=16, epochs=1, patience=1, batch_size=64).fit(data, None, seed=0)


def test_jeffrey_for_learned_reasoner_is_its_hard_answers_mixed(kb, learned):
    q = {"class": "cup", "material": {"glass": 0.6, "plastic": 0.4}}
    soft = kb.ask(q, target="room", reasoner=learned)
    glass = kb.ask({"class": "cup", "material": "glass"}, target="room", reasoner=learned)
    plastic = kb.ask({"class": "cup", "material": "plastic"}, target="room", reasoner=learned)
    for room in glass.values:
        # float32 forward passes differ by ~1e-7 between batch sizes
        assert soft[room] == pytest.approx(0.6 * glass[room] + 0.4 * plastic[room], abs=1e-6)


def test_virtual_for_learned_reasoner_is_weighted_by_its_own_prior(kb, learned):
    lik = {"glass": 0.6, "plastic": 0.4, "metal": 0.2}
    got = kb.ask({"class": "cup", "material": likelihood(lik)}, target="room", reasoner=learned)
    prior = kb.ask({"class": "cup"}, target="material", reasoner=learned)
    w = {m: lik[m] * prior[m] for m in lik}
    z = sum(w.values())
    hard = {m: kb.ask({"class": "cup", "material": m}, target="room", reasoner=learned) for m in lik}
    for room in got.values:
        assert got[room] == pytest.approx(sum(w[m] / z * hard[m][room] for m in lik), abs=1e-6)


def test_joint_with_virtual_evidence_sums_to_one(kb, bayes):
    d = kb.ask({"class": likelihood({"cup": 1, "bowl": 1})}, target=["room", "location"], reasoner=bayes)
    assert float(d.probs.sum()) == pytest.approx(1.0)


@pytest.mark.parametrize("weights,match", [
    ({"glass": -0.5, "plastic": 1.5}, "negative"),
    ({"glass": math.nan, "plastic": 1.0}, "finite"),
    ({"glass": math.inf}, "finite"),
    ({"glass": 0.0, "plastic": 0.0}, "every weight is zero"),
    ({}, "no values"),
    ({"glass": "lots"}, "not a number"),
])
@pytest.mark.parametrize("make", [lambda w: w, belief, likelihood])
def test_bad_weights_are_refused(kb, bayes, weights, match, make):
    with pytest.raises(QueryError, match=match):
        kb.ask({"class": "cup", "material": make(weights)}, target="room", reasoner=bayes)


def test_negative_weights_no_longer_give_an_answer_summing_to_two(kb, bayes):
    with pytest.raises(QueryError, match="material"):
        kb.ask({"material": {"glass": 2.0, "plastic": -1.0}}, target="room", reasoner=bayes)


def test_unknown_soft_value_suggests(kb, bayes):
    with pytest.raises(Exception, match="glass"):
        kb.ask({"material": likelihood({"glas": 1.0})}, target="room", reasoner=bayes)


def test_likelihood_ruling_out_everything_possible_is_an_error(count_reasoner, observations):
    small = KnowledgeBase("link")
    small.observe(observations)            # every sponge there is foam
    with pytest.raises(QueryError, match="zero probability"):
        small.ask({"class": "sponge", "material": likelihood({"glass": 1.0})}, target="room",
                  reasoner="test-count")


def test_chain_joint_is_the_product_of_conditionals(schema, bayes):
    predict = checked_predict(bayes, schema)
    cup = schema.value_id("class", "cup")
    vals, probs = chain_joint(predict, schema, [[cup]], [[schema.role_id("room"), schema.role_id("dampness")]])[0]
    assert probs.sum() == pytest.approx(1.0)
    room = predict(QueryBatch.from_lists([[cup]], [schema.role_id("room")]))[0]
    k = schema.value_id("room", "kitchen")
    damp = predict(QueryBatch.from_lists([[cup, k]], [schema.role_id("dampness")]))[0]
    wet = schema.value_id("dampness", "wet")
    row = np.flatnonzero((vals[:, 0] == k) & (vals[:, 1] == wet))
    assert probs[row[0]] == pytest.approx(room[k] * damp[wet])
