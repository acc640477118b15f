"""The persistence reasoner and an object's own habits: the fit uses the own reports on worlds whose
objects have habits and ignores them on worlds whose objects have none; the home posterior is exact."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from linkkb.ontology import Dataset
from linkkb.ontology.generators.temporal import TemporalHousehold
from linkkb.ontology.histories import encode_history, group_by_object
from linkkb.reasoners.registry import create
from linkkb.reasoners.temporal import Persistence, training_cursors, transitions
from linkkb.reasoners.temporal_habits import HOME_LEVELS, home_shift


@functools.lru_cache(maxsize=None)
def training_data(habits: bool):
    """The training transitions of a small household world (with or without habits), once."""
    w = TemporalHousehold(1, n_objects=70, habits=habits)
    s = w.schema
    obs = w.sample()[0]
    hist = [encode_history(s, o, k) for k, o in group_by_object(obs).items()]
    static = create("cooccur", s).fit(Dataset.from_observations(s, obs))
    return s, transitions(s, training_cursors(hist), static)


def fitted(habits: bool, model: str) -> Persistence:
    s, data = training_data(habits)
    return Persistence(s, habits=model).fit_transitions(data)


@pytest.mark.parametrize("model", ["dirichlet", "home"])
def test_the_fit_uses_own_reports_only_where_objects_have_habits(model):
    plain, habits = fitted(False, model), fitted(True, model)
    s = plain.schema
    place = [s.role_id("room"), s.role_id("location")]
    if model == "dirichlet":
        assert all(habits.kappa[r] <= 30 for r in place) and all(plain.kappa[r] >= 100 for r in place)
    else:
        assert all(habits.home[r] > 0 for r in place) and all(plain.home[r] == 0 for r in place)
        assert plain.fit_info["home_weight"]["room"] == 0.0


def test_the_home_posterior_is_exact():
    p = np.array([[0.5, 0.3, 0.15, 0.05]])
    counts = np.array([[1.0, 0.0, 3.0, 0.0]])
    w = 0.4
    got = home_shift(counts, p, np.array([w]))[0]
    want = np.zeros(4)
    total = 1 - w
    for rho in HOME_LEVELS:                       # enumerate (rho, home): prior x likelihood of the counts
        for h in range(4):
            pi = (1 - rho) * p[0] + rho * np.eye(4)[h]
            lik = np.prod(pi ** counts[0]) / np.prod(p[0] ** counts[0])
            post = w / len(HOME_LEVELS) * p[0, h] * lik
            total += post
            want[h] += rho * post
    np.testing.assert_allclose(got, want / total, rtol=1e-10)
    one = home_shift(np.array([[0.0, 1.0, 0.0, 0.0]]), p, np.array([w]))[0]
    assert abs(one.sum() - w * HOME_LEVELS.mean()) < 1e-12        # one report: rho as a priori
    assert np.all(home_shift(counts, p, np.array([0.0])) == 0)      # weight 0: the static answer alone


def test_a_bad_habit_model_is_one_error():
    from linkkb.ontology import ModelError

    w = TemporalHousehold(1, n_objects=4)
    with pytest.raises(ModelError, match="habits must be one of"):
        Persistence(w.schema, habits="own").fit_transitions(None)
