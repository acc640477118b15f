"""Object memory: temporal worlds and their exact filter, the persistence reasoner, object-anchored
asks, find, and the bad-input errors."""

from __future__ import annotations

import numpy as np
import pytest

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import Observation, QueryError, load_schema
from linkkb.ontology.generators.temporal import TemporalHousehold
from linkkb.ontology.histories import encode_history, format_time, parse_time
from linkkb.reasoners.base import read_model_config
from linkkb.reasoners.registry import create
from linkkb.reasoners.temporal import Cursor, Persistence, training_cursors, transitions


@pytest.fixture(scope="module")
def world():
    w = TemporalHousehold(5, n_objects=16)
    return w, *w.sample()


def test_parse_time_reads_iso_and_rejects_words():
    assert parse_time("1970-01-01T01:00:00Z") == 3600.0
    assert parse_time("1970-01-01T01:00:00+01:00") == 0.0
    assert format_time(parse_time("2027-01-05T10:00:00Z")) == "2027-01-05T10:00:00Z"
    with pytest.raises(QueryError, match="ISO-8601"):
        parse_time("yesterday")


def test_history_reports_conflicts_and_orders_by_time():
    s = load_schema("link")
    obs = [Observation.make("class=cup material=glass location=in_sink", 1, time="2027-01-01T10:00:00Z"),
           Observation.make("class=cup material=plastic location=on_counter", 1, time="2027-01-01T09:00:00Z")]
    h = encode_history(s, obs)
    assert h.conflicts == {"material": ("plastic", "glass")}
    assert ("material", "glass") not in h.fixed_pairs() and ("class", "cup") in h.fixed_pairs()
    loc = h.roles.index(s.role_id("location"))
    assert h.last_seen(loc)[0] == s.value_id("location", "in_sink")


def test_filter_forgets_to_the_stationary_marginal(world):
    w, obs, classes, _ = world
    c = classes["0"]
    s = w.schema
    times = [0.0]
    reports = [{s.role_id("location"): s.roles[s.role_id("location")].values.index("in_sink")}]
    late = w.filter(c, times, reports, queries=[1e9])[-1]
    place = w.groups[0]
    px = w.stationary[c] @ place.prior[c]
    loc = s.role_id("location")
    expect = np.bincount(place.maps[1], weights=px, minlength=len(s.roles[loc].values)) @ w.noise[loc]
    np.testing.assert_allclose(late[loc], expect, atol=1e-9)
    soon = w.filter(c, times, reports, queries=[1.0])[-1][loc]
    assert int(np.argmax(soon)) == reports[0][loc] and soon.max() > 0.5


def test_persistence_mixes_memory_and_habit(world):
    w, obs, classes, _ = world
    s = w.schema
    from linkkb.ontology import Dataset
    from linkkb.ontology.histories import group_by_object

    hist = [encode_history(s, o, k) for k, o in group_by_object(obs).items()]
    static = create("cooccur", s).fit(Dataset.from_observations(s, obs))
    model = Persistence(s).fit_transitions(transitions(s, training_cursors(hist), static))
    h = hist[0]
    j = h.roles.index(s.role_id("location"))
    last, t_last = h.last_seen(j)
    data = transitions(s, [Cursor(h, t_last + 1.0, j), Cursor(h, t_last + 1e8, j)], static)
    p = model.predict_transitions(data)
    np.testing.assert_allclose(p.sum(1), 1.0)
    assert (p[:, s.value_role != s.role_id("location")] == 0).all()
    assert int(np.argmax(p[0])) == last and p[0, last] > 0.8
    kappa = model.kappa[s.role_id("location")]          # a week later: the habit, shrunk to its own reports
    habit = (data.own[1] + kappa * data.long[1]) / (data.own[1].sum() + kappa)
    np.testing.assert_allclose(p[1], habit, atol=1e-6)


def test_persistence_saves_as_safetensors(world, tmp_path):
    w, obs, _, _ = world
    s = w.schema
    from linkkb.ontology import Dataset
    from linkkb.ontology.histories import group_by_object

    hist = [encode_history(s, o, k) for k, o in group_by_object(obs).items()]
    static = create("cooccur", s).fit(Dataset.from_observations(s, obs))
    model = Persistence(s).fit_transitions(transitions(s, training_cursors(hist), static))
    model.save(tmp_path / "m")
    assert read_model_config(tmp_path / "m")["reasoner"] == "persistence"
    again = Persistence(s)
    from safetensors.numpy import load_file

    again.load_state(load_file(str(tmp_path / "m" / "weights.safetensors")))
    np.testing.assert_array_equal(again.lam, model.lam)


@pytest.fixture(scope="module")
def kb(world):
    w, obs, _, _ = world
    k = KnowledgeBase(schema=w.schema)
    k.observe(obs)
    k.observe(Observation.make("class=cup material=glass color=red cleanliness=clean location=in_cabinet room=kitchen",
                               "mug", time="2027-02-20T08:00:00Z"))
    k.observe(Observation.make("class=cup material=plastic color=red location=on_desk room=study",
                               "mug", time="2027-02-20T09:00:00Z"))
    yield k
    k.close()


def test_object_ask_uses_the_history_and_reports_conflicts(kb):
    d = kb.ask({}, "location", object="mug", at="2027-02-20T09:01:00Z", reasoner="cooccur")
    assert d.best == "on_desk" and d.object_id == "mug" and d.last_seen == "2027-02-20T09:00:00Z"
    assert d.conflicts == {"material": ["glass", "plastic"]}
    m = kb.ask({}, "material", object="mug", reasoner="cooccur")
    assert m["glass"] == m["plastic"] == 0.5


@pytest.mark.parametrize("kwargs, match", [
    ({"object": "mugg"}, "did you mean 'mug'"),
    ({"object": "mug", "at": "2027-02-19T00:00:00Z"}, "before the first sighting"),
    ({"object": "mug", "at": "next tuesday"}, "ISO-8601"),
])
def test_object_ask_bad_input(kb, kwargs, match):
    with pytest.raises(QueryError, match=match):
        kb.ask({}, "location", reasoner="cooccur", **kwargs)


def test_find_ranks_the_known_red_cup_first(kb):
    from linkkb.adapters.language.resolve import resolve

    found = resolve(kb, "the red cup", at="2027-02-20T09:05:00Z")
    assert found[0].object_id == "mug" and found[0].place["location"] == "on_desk"
    assert all(a.probability >= b.probability for a, b in zip(found, found[1:]))


@pytest.mark.filterwarnings("ignore:Using .httpx.")
def test_find_over_http(kb):
    from fastapi.testclient import TestClient

    from linkkb.app.service import create_app

    with TestClient(create_app(kb, reasoner="cooccur")) as c:
        r = c.post("/find", json={"description": "the red cup", "at": "2027-02-20T09:05:00Z", "top_k": 3})
        assert r.status_code == 200 and r.json()["objects"][0]["object_id"] == "mug"
        bad = c.post("/find", json={"description": "the red gup"})
        assert bad.status_code == 422 and "gup" in bad.json()["error"]


def test_family_filter_infers_the_type_and_tracks():
    from linkkb.ontology.generators.family import generate_world
    from linkkb.ontology.generators.temporal_family import TemporalFamily
    from linkkb.ontology.histories import group_by_object

    w = TemporalFamily(generate_world(3, n_classes=3, objects_per_class=3))
    obs, classes, truth = w.sample()
    assert len({o.object_id for o in obs}) == 9 and all(o.time for o in obs)
    one = group_by_object(obs)["0"]
    pred = w.predictive(classes["0"], one)
    assert len(pred) == len(one) - 1
    s = w.schema
    tracked = [r for r, role in enumerate(s.roles) if role.mutable and not role.multi_valued]
    for p in pred:
        assert set(tracked) <= set(p)
        for r in tracked:
            assert abs(p[r].sum() - 1) < 1e-9 and len(p[r]) == len(s.roles[r].values)


def test_planner_starts_from_the_known_objects_place(kb):
    from linkkb.adapters.planner import example_home
    from linkkb.adapters.planner.known_object import known_object_places, plan_known_object

    home = example_home()
    places = known_object_places(kb, "mug", at="2027-02-20T09:01:00Z")
    best = max(places, key=places.get)
    assert best == ("study", "on_desk") and best in home
    assert plan_known_object(home, kb, "mug", at="2027-02-20T09:01:00Z").order[0] == best


def test_object_tracking_task_scores_every_method_per_bin():
    from linkkb.reasoners.evaluation.tracking import BINS, METHODS, evaluate_tracking

    res = evaluate_tracking(TemporalHousehold(7, n_objects=30), static="cooccur")
    assert [b["bin"] for b in res.bins] == [name for _, _, name in BINS]
    assert sum(b["n"] for b in res.bins) == res.overall["n"] == res.info["questions"] > 300
    nll = {m: res.overall[m]["nll"] for m in METHODS}
    assert nll["filter"] == min(nll.values())          # the exact posterior is the ceiling
    assert res.overall["temporal"]["mrr"] > res.overall["habit"]["mrr"]
    assert "ratio" in res.table()
