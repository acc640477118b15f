"""kb.search (joint vs product), the networkx search planner against brute force, and
next_best_observation against a hand computation."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.adapters.planner import expected_cost, example_home, home_from_dict, plan_search
from linkkb.ontology import QueryError
from linkkb.ontology.evidence import likelihood
from linkkb.reasoners.bayes import Bayes


@pytest.fixture(scope="module")
def kb():
    return KnowledgeBase("link")


@pytest.fixture(scope="module")
def bayes(kb):
    return Bayes(kb.schema)


def test_search_uses_the_joint_for_exact_reasoners(kb, bayes):
    r = kb.search({"class": "cup", "material": "glass"}, reasoner=bayes, top_k=None)
    assert r.mode == "joint"
    joint = kb.ask({"class": "cup", "material": "glass"}, target=["room", "location"], reasoner=bayes)
    assert [h.values for h in r][:10] == list(joint.values[:10])
    assert sum(h.probability for h in r) == pytest.approx(1.0)


def test_search_product_mode_is_the_papers_product_of_marginals(kb, bayes):
    r = kb.search({"class": "cup"}, reasoner=bayes, mode="product", top_k=5)
    room = kb.ask({"class": "cup"}, target="room", reasoner=bayes)
    loc = kb.ask({"class": "cup"}, target="location", reasoner=bayes)
    for h in r:
        assert h.probability == pytest.approx(room[h["room"]] * loc[h["location"]])
    assert [h.probability for h in r] == sorted((h.probability for h in r), reverse=True)


def test_search_with_given_room_ranks_locations(kb, bayes):
    r = kb.search({"class": "can", "room": "kitchen"}, reasoner=bayes)
    assert r.mode == "given-room" and {h["room"] for h in r} == {"kitchen"}


def test_search_takes_soft_evidence(kb, bayes):
    r = kb.search({"class": likelihood({"cup": 1, "bowl": 1}), "cleanliness": "dirty"}, reasoner=bayes, top_k=3)
    assert len(r) == 3 and r.hits[0].probability >= r.hits[1].probability


def small_home():
    return home_from_dict({"start": "hall", "doors": [("hall", "kitchen", 2.0), ("hall", "bedroom", 5.0),
                                                       ("kitchen", "bedroom", 4.0)],
                           "furniture": {"hall": {"on_shelf": 1.0}, "kitchen": {"in_sink": 1.0, "on_counter": 0.5,
                                                                                "in_cabinet": 2.0},
                                         "bedroom": {"on_bed": 1.0, "on_nightstand": 2.0}}})


@pytest.mark.parametrize("seed", range(6))
def test_plan_is_optimal_against_brute_force(seed):
    home = small_home()
    places = [n for n in home if isinstance(n, tuple)]
    rng = np.random.default_rng(seed)
    p = rng.dirichlet(np.ones(len(places)) * 0.7)
    probs = dict(zip(places, p))
    plan = plan_search(home, probs)
    lengths = dict(nx.all_pairs_dijkstra_path_length(home, weight="weight"))
    dist = lambda a, b: lengths[a][b]  # noqa: E731
    best = min(expected_cost(order, probs, dist, "hall") for order in itertools.permutations(places))
    assert plan.exact and plan.expected_cost == pytest.approx(best)
    assert expected_cost(plan.order, probs, dist, "hall") == pytest.approx(plan.expected_cost)


def test_plan_renormalises_over_the_home_and_reports_the_rest():
    home = small_home()
    plan = plan_search(home, {("kitchen", "in_sink"): 0.3, ("kitchen", "on_counter"): 0.1, ("garage", "on_shelf"): 0.6})
    assert plan.outside_home == pytest.approx(0.6) and sum(plan.probabilities) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no probability"):
        plan_search(home, {("garage", "on_shelf"): 1.0})


def test_plan_for_a_kb_answer_on_the_example_home(kb, bayes):
    r = kb.search({"class": "cup", "cleanliness": "dirty"}, reasoner=bayes, top_k=None)
    plan = plan_search(example_home(), {h.values: h.probability for h in r}, exact_limit=8)
    assert len(plan.order) == len(set(plan.order)) and not plan.exact


def test_a_larger_exact_part_is_no_worse_and_no_move_improves_the_plan(kb, bayes):
    """The exact head, the greedy tail and the relocation pass: a plan is never worse than the
    improved all-greedy one (exact_limit=0), and no single move of one place lowers its cost."""
    home = example_home()
    lengths = dict(nx.all_pairs_dijkstra_path_length(home, weight="weight"))
    dist = lambda a, b: lengths[a][b]  # noqa: E731
    for known in ({"class": "cup", "cleanliness": "clean", "material": "glass"}, {"class": "can"}):
        r = kb.search(known, reasoner=bayes, top_k=None)
        probs = {h.values: h.probability for h in r}
        plans = {e: plan_search(home, probs, exact_limit=e) for e in (0, 8, 10, 12)}
        assert all(p.expected_cost <= plans[0].expected_cost + 1e-9 for p in plans.values())
        order, start = list(plans[12].order), home.graph["start"]
        prob = dict(zip(order, plans[12].probabilities))
        for i in range(len(order)):
            rest = order[:i] + order[i + 1:]
            for j in range(len(order)):
                moved = rest[:j] + [order[i]] + rest[j:]
                assert expected_cost(moved, prob, dist, start) >= plans[12].expected_cost - 1e-9
        assert plans[12].unit == "m" and "until found: " in plans[12].table() and " m " in plans[12].table()


def test_next_best_observation_matches_a_hand_computation(kb, bayes):
    actions = {"dampness": 1.0, "material": 3.0, "temperature": 1.0}
    plan = kb.next_best_observation({"class": "cup"}, "room", actions, reasoner=bayes)

    def H(d):
        p = np.asarray(d.probs)
        p = p[p > 0]
        return float(-(p * np.log2(p)).sum())

    h0 = H(kb.ask({"class": "cup"}, target="room", reasoner=bayes))
    for s in plan.ranked:
        pa = kb.ask({"class": "cup"}, target=s.role, reasoner=bayes)
        eh = sum(p * H(kb.ask({"class": "cup", s.role: v}, target="room", reasoner=bayes)) for v, p in pa if p > 0)
        assert s.gain == pytest.approx(max(0.0, h0 - eh), abs=1e-9)
        assert s.gain_per_cost == pytest.approx(s.gain / actions[s.role])
    assert [s.gain_per_cost for s in plan.ranked] == sorted((s.gain_per_cost for s in plan.ranked), reverse=True)


def test_next_best_observation_skips_known_roles_and_refuses_bad_costs(kb, bayes):
    plan = kb.next_best_observation({"class": "cup", "dampness": "wet"}, "room", {"dampness": 1, "temperature": 1},
                                    reasoner=bayes)
    assert [s.role for s in plan.ranked] == ["temperature"]
    with pytest.raises(QueryError, match="cost"):
        kb.next_best_observation({"class": "cup"}, "room", {"temperature": 0}, reasoner=bayes)
    with pytest.raises(QueryError, match="no action"):
        kb.next_best_observation({"class": "cup"}, "room", {"room": 1}, reasoner=bayes)


def test_example_script_prints_a_plan_for_a_command():
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "plan_search.py"
    out = subprocess.run([sys.executable, str(script), "find a dirty cup", "--exact", "6"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "expected travel until found" in out.stdout and " 1  " in out.stdout
    bad = subprocess.run([sys.executable, str(script), "find the zorblax"], capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "zorblax" in bad.stderr
