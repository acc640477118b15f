"""Temporal worlds with personal habits: the habit filter is exact (against the joint Markov chain),
habit-free draws are untouched, and habitual objects are found at home."""

from __future__ import annotations

import itertools

import numpy as np

from linkkb.ontology.generators.habits import HabitFilter, Habits, habit_table, home_distribution
from linkkb.ontology.generators.temporal import Group, HubModel, TemporalHousehold, reports_of, run_filter
from linkkb.ontology.histories import parse_time


def tiny_hub() -> HubModel:
    """Two activities; a habit group of three values (role 0) and a second group of two (role 1)."""
    p_home = np.array([[0.6, 0.3, 0.1], [0.1, 0.2, 0.7]])
    p_other = np.array([[0.8, 0.2], [0.3, 0.7]])
    groups = [Group("home", 1 / 50.0, p_home[None], (0,), (np.arange(3),)),
              Group("other", 1 / 20.0, p_other[None], (1,), (np.arange(2),))]
    noise = {0: 0.9 * np.eye(3) + 0.1 / 3, 1: 0.95 * np.eye(2) + 0.05 / 2}
    jump = np.array([[0.3, 0.7], [0.6, 0.4]])
    stat = np.array([6 / 13, 7 / 13])                    # stationary distribution of ``jump``
    return HubModel(stat, 1 / 100.0, jump, groups, [p_home, p_other], noise)


def joint_chain(hub: HubModel, tables: list[np.ndarray]) -> tuple[list[tuple[int, int, int]], np.ndarray]:
    """The generator of the whole process (activity, both groups) for one habit table."""
    states = list(itertools.product(range(2), range(3), range(2)))
    p2 = hub.priors[1]
    q = np.zeros((len(states), len(states)))
    for i, (a, x1, x2) in enumerate(states):
        for j, (b, y1, y2) in enumerate(states):
            rate = hub.rate * hub.jump[a, b] * tables[b][y1] * p2[b, y2]
            if b == a and y2 == x2:
                rate += hub.groups[0].rate * tables[a][y1]
            if b == a and y1 == x1:
                rate += hub.groups[1].rate * p2[a, y2]
            q[i, j] += rate
    return states, q - np.diag(q.sum(1))


def propagator(q: np.ndarray, d: float) -> np.ndarray:
    """``exp(Q d)`` by eigendecomposition (independent of the worlds' own matrix exponential)."""
    v, vecs = np.linalg.eig(q)
    return np.real(vecs @ np.diag(np.exp(v * d)) @ np.linalg.inv(vecs))


def brute_force(hub: HubModel, hyps: list[tuple[int, float]], prior: np.ndarray, times: list[float],
                reports: list[dict[int, int]]) -> tuple[list[dict[int, np.ndarray]], float]:
    """Predictive before each sighting after the first, by the joint chain over (habit, state)."""
    beliefs, gens = [], []
    for (home, rho), pk in zip(hyps, prior):
        table = habit_table(hub.priors[0], home, rho)
        states, q = joint_chain(hub, list(table))
        beliefs.append(np.array([pk * hub.stationary[a] * table[a, x1] * hub.priors[1][a, x2]
                                 for a, x1, x2 in states]))
        gens.append(q)
    b = np.stack(beliefs)
    out, log_z = [], 0.0
    for k, (t, rep) in enumerate(zip(times, reports)):
        if k:
            d = t - times[k - 1]
            b = np.stack([row @ propagator(g, d) for row, g in zip(b, gens)])
            pred = {}
            for r in (0, 1):
                true = np.zeros(hub.noise[r].shape[0])
                for i, s in enumerate(states):
                    true[s[1 + r]] += b[:, i].sum()
                pred[r] = true @ hub.noise[r]
            out.append(pred)
        lik = np.array([np.prod([hub.noise[r][s[1 + r], v] for r, v in rep.items()]) for s in states])
        b = b * lik
        log_z += np.log(b.sum())
        b = b / b.sum()
    return out, log_z


def test_habit_filter_is_exact_against_the_joint_chain():
    hub = tiny_hub()
    hyps = [(-1, 0.0), (0, 0.5), (2, 0.5), (0, 0.85), (1, 0.85), (2, 0.85)]
    prior = np.array([0.3, 0.1, 0.15, 0.2, 0.1, 0.15])
    times = [0.0, 5.0, 40.0, 41.0, 300.0, 2000.0, 2003.0]
    reports = [{0: 2, 1: 0}, {0: 2}, {1: 1}, {0: 0, 1: 1}, {0: 2, 1: 0}, {}, {0: 1}]
    f = HabitFilter(hub, 0, hyps, prior)
    got, _ = run_filter(hub, times, reports, belief=f)
    want, log_z = brute_force(hub, hyps, prior, times, reports)
    assert len(got) == len(want) == len(times) - 1
    for g, w in zip(got, want):
        for r in (0, 1):
            np.testing.assert_allclose(g[r], w[r], atol=1e-10)
    np.testing.assert_allclose(f.log_evidence, log_z, atol=1e-9)
    post = f.habit_posterior()
    assert abs(post.sum() - 1) < 1e-12 and post[hyps.index((2, 0.85))] > prior[hyps.index((2, 0.85))]


def test_a_world_whose_objects_have_no_habits_is_drawn_as_before():
    plain = TemporalHousehold(4, n_objects=12)
    none = TemporalHousehold(4, n_objects=12, habits=True)
    none.habit = Habits(np.tile([1.0, 0.0, 0.0], (plain.base.nc, 1)))       # every object rho = 0
    a, b = plain.sample()[0], none.sample()[0]
    assert [(o.pairs, o.time, o.object_id) for o in a] == [(o.pairs, o.time, o.object_id) for o in b]
    assert plain.name == "household-temporal-4" and none.name == "household-temporal-habits-4"


def test_habitual_objects_are_found_at_home_and_the_filter_knows_it():
    w = TemporalHousehold(2, n_objects=60, habits=True)
    obs, classes, truth = w.sample()
    rho = np.array([w.object_habits[o.object_id][1] for o in obs])
    home = np.array([w.object_habits[o.object_id][0] for o in obs])
    at_home = np.array([t["place"] for t in truth]) == home
    assert {0.0, 0.5, 0.85} == set(rho)
    assert at_home[rho == 0.85].mean() > 0.8 and at_home[rho == 0.5].mean() > 0.4
    marg = w.place_marginal(0)
    homes = home_distribution(marg)
    assert abs(homes.sum() - 1) < 1e-12 and (homes > 0).sum() <= 8
    assert set(np.flatnonzero(homes)) == set(np.argsort(-marg, kind="stable")[:(homes > 0).sum()])
    s = w.schema
    loc = s.role_id("location")
    sticky = [o for o, (_, r) in w.object_habits.items() if r == 0.85]
    assert len(sticky) >= 3
    for oid in sticky[:3]:
        mine = sorted((o for o in obs if o.object_id == oid), key=lambda o: o.time)
        times = [parse_time(o.time) for o in mine]
        week = w.filter(classes[oid], times, [reports_of(s, o) for o in mine], queries=[times[-1] + 7 * 86400])[-1]
        plain = TemporalHousehold(2, n_objects=60).filter(classes[oid], [0.0], [{}], queries=[7 * 86400])[-1]
        home_loc = int(w.groups[0].maps[1][w.object_habits[oid][0]])
        assert week[loc].argmax() == home_loc and week[loc][home_loc] > plain[loc][home_loc] + 0.3



def test_family_worlds_with_habits_track_every_role():
    from linkkb.ontology.generators.family import generate_world
    from linkkb.ontology.generators.temporal_family import TemporalFamily
    from linkkb.ontology.histories import group_by_object

    world = generate_world(3, n_classes=3, objects_per_class=4)
    plain, habits = TemporalFamily(world), TemporalFamily(world, habits=True)
    assert habits.name == plain.name + "-habits"
    obs, classes, truth = habits.sample()
    assert len(habits.object_habits) == 12 and any(r > 0 for _, r in habits.object_habits.values())
    s = habits.schema
    tracked = [r for r, role in enumerate(s.roles) if role.mutable and not role.multi_valued]
    for oid, one in group_by_object(obs).items():
        one = sorted(one, key=lambda o: o.time)
        pred = habits.predictive(classes[oid], one)
        assert len(pred) == len(one) - 1
        for p in pred:
            for r in tracked:
                assert abs(p[r].sum() - 1) < 1e-9 and len(p[r]) == len(s.roles[r].values)
