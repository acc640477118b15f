"""Object memory on a robot's real day: untimed and mixed data, the stored state in the KB folder,
answers that hold together (joint place, total order, last seen at or before at), and the same
memory on every surface (Python, CLI, HTTP) with its bad-input errors."""

from __future__ import annotations

import subprocess
import sys

import pytest

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import Observation, QueryError
from linkkb.ontology.generators.temporal import TemporalHousehold

CUP = "class=cup material=ceramic color=white"


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "linkkb", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def household():
    """The built-in household KB: no observation has a time."""
    kb = KnowledgeBase.from_sources([], "link")
    yield kb
    kb.close()


def test_untimed_observations_give_no_last_sighting(household):
    assert all(o.time is None for o in household.observations()[:50])
    d = household.ask({}, "location", object="3", reasoner="cooccur")
    assert d.untimed and d.last_seen is None and "untimed" in d.note and d.at is None
    assert d.probs[0] < 0.5                      # 13 instances in 9 places: no confident "last seen"
    found = household.find("class=cup", reasoner="cooccur", top_k=3)
    assert found and all(f.untimed and f.last_seen is None for f in found)


@pytest.fixture()
def day(tmp_path):
    """A KB folder: five white cups seen at known times, one glass also known from untimed data."""
    kb = KnowledgeBase("link", path=tmp_path / "kb")
    for i in range(5):
        kb.observe(Observation.make(f"{CUP} location=in_cabinet room=kitchen", f"cup{i}",
                                    time=f"2027-03-01T0{i + 1}:00:00Z"))
    kb.observe([Observation.make("class=bottle location=on_dining_table room=dining_room", "glass")] * 1
               + [Observation.make("class=bottle location=on_dining_table room=dining_room", "glass",
                                   instance_id=str(k)) for k in range(7)]
               + [Observation.make("class=bottle location=in_sink room=kitchen", "glass",
                                   time="2027-02-01T10:00:00Z")])
    yield kb
    kb.close()


def test_mixed_data_last_seen_comes_from_timed_sightings_only(day):
    d = day.ask({}, "location", object="glass", reasoner="cooccur", at="2027-03-01T12:00:00Z")
    assert not d.untimed and d.last_seen == "2027-02-01T10:00:00Z"
    assert d.best == "on_dining_table"          # a month later its habit (8 of 9 reports) wins


def test_ties_break_by_recency_then_id_and_top_k_is_a_prefix(day):
    five = day.find("class=cup", reasoner="cooccur", top_k=5)
    assert [f.object_id for f in five] == ["cup4", "cup3", "cup2", "cup1", "cup0"]
    assert "seen more recently" in five[0].note
    for k in range(1, 5):
        assert [f.object_id for f in day.find("class=cup", reasoner="cooccur", top_k=k)] == \
            [f.object_id for f in five[:k]]


def test_last_seen_is_at_or_before_at(day):
    found = day.find("class=cup", reasoner="cooccur", at="2027-03-01T02:30:00Z", top_k=5)
    assert {f.object_id: f.last_seen for f in found} == {"cup1": "2027-03-01T02:00:00Z",
                                                          "cup0": "2027-03-01T01:00:00Z"}


def test_the_place_is_one_joint_place(day):
    f = day.find("class=bottle", reasoner="cooccur", at="2027-02-01T10:10:00Z")[0]
    assert f.place == {"room": "kitchen", "location": "in_sink"}
    joint = day.ask({}, ["room", "location"], object="glass", reasoner="cooccur", at="2027-02-01T10:10:00Z")
    assert joint.best == ("kitchen", "in_sink") and abs(joint.probs.sum() - 1) < 1e-9
    assert joint[("kitchen", "in_sink")] == pytest.approx(f.place_probability)


def test_the_state_is_kept_in_the_folder_and_extended_by_observe(day, tmp_path):
    from linkkb.facts import observed as state
    from linkkb.memory.objects import memory_of

    day.find("class=cup", reasoner="cooccur")
    memory = memory_of(day)
    n = len(memory.observed)
    assert state.load(day.path, day.data_version) is not None
    day.observe(Observation.make(f"{CUP} location=on_desk room=study", "cup0", time="2027-03-01T09:00:00Z"))
    assert memory.version == day.data_version and len(memory.observed) == n + 1     # folded in, not re-read
    again = state.load(day.path, day.data_version)
    assert again is not None and len(again) == n + 1
    assert day.find("class=cup", reasoner="cooccur", top_k=1)[0].object_id == "cup0"


def test_kb_find_takes_words(day):
    assert day.find("a cup", reasoner="cooccur", top_k=5)[0].object_id == "cup4"


def test_at_without_object_is_one_clear_error(day):
    with pytest.raises(QueryError, match="needs object"):
        day.ask("class=cup", "location", at="2027-03-01T00:00:00Z")
    r = cli("ask", "class=cup", "--target", "location", "--at", "2027-03-01T00:00:00Z", "--kb", str(day.path))
    assert r.returncode == 2 and r.stderr.strip().startswith("error:") and "--object" in r.stderr
    assert "Traceback" not in r.stderr


def test_http_object_ask_find_and_their_errors(day):
    from fastapi.testclient import TestClient

    from linkkb.app.service import create_app

    with TestClient(create_app(day, reasoner="cooccur")) as c:
        r = c.post("/ask", json={"target": "location", "object": "glass", "at": "2027-02-01T10:10:00Z"})
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["object_id"] == "glass" and body["values"][0] == "in_sink" and body["last_seen"]
        bad = c.post("/ask", json={"target": "location", "object": "glass", "at": "noon"})
        assert bad.status_code == 422 and bad.json()["field"] == "at"
        bad = c.post("/find", json={"description": "class=cup", "at": "3000-99-99T00:00:00Z"})
        assert bad.status_code == 422 and bad.json()["field"] == "at"
        slow = c.post("/find", json={"description": "class=cup", "reasoner": "link-ar"})
        assert slow.status_code == 409 and "linkkb train" in slow.json()["error"]
        assert slow.json()["field"] == "reasoner"
        none = c.post("/find", json={"description": "class=bowl"})
        assert none.status_code == 200 and none.json()["objects"] == [] and "none of the" in none.json()["reason"]
        obs = c.post("/observations", json={"observations": [{"properties": {"class": "cup"}, "time": "garbage"}]})
        assert obs.status_code == 422 and obs.json()["field"] == "observations.0.time"


def test_find_on_a_remote_store(sparql_server, tmp_path):
    url = f"{sparql_server}/query"
    kb = KnowledgeBase("link", store="sparql", endpoint=url)
    kb.observe(Observation.make(f"{CUP} location=in_sink room=kitchen", "remote-c1", time="2027-03-01T01:00:00Z"))
    kb.close()
    r = cli("find", "class=cup", "--store", "sparql", "--endpoint", url, "--json", "--top", "10000")
    assert r.returncode == 0, r.stderr
    assert '"object_id": "remote-c1"' in r.stdout


def test_a_temporal_world_kb_answers_in_a_new_process_from_the_folder(tmp_path):
    w = TemporalHousehold(3, n_objects=6)
    obs, _, _ = w.sample()
    with KnowledgeBase(schema=w.schema, path=tmp_path / "t") as kb:
        kb.observe(obs)
        first = kb.find("class=cup", reasoner="cooccur", top_k=3)
    with KnowledgeBase(path=tmp_path / "t", read_only=True) as kb:
        assert [f.object_id for f in kb.find("class=cup", reasoner="cooccur", top_k=3)] == \
            [f.object_id for f in first]
    assert list((tmp_path / "t" / "memory").glob("persistence-over-cooccur/weights.safetensors"))
    r = cli("train", "--reasoner", "persistence", "--kb", str(tmp_path / "t"))
    assert r.returncode == 0, r.stderr
    assert "fitted persistence over cooccur" in r.stdout and (tmp_path / "t" / "models" / "cooccur").is_dir()


def test_histories_of_the_whole_kb_equal_those_of_each_object():
    import numpy as np

    from linkkb.facts.observed import HistoryMap, empty
    from linkkb.ontology.histories import encode_ids

    w = TemporalHousehold(1, n_objects=8)
    obs, _, _ = w.sample()
    s = w.schema
    rows = [(o.object_id, float("nan") if i % 7 == 0 else float(i % 50), sorted({s.value_id(r, v) for r, v in o.pairs}))
            for i, o in enumerate(obs)]
    observed = empty().appended(rows)
    many = observed.histories(s)
    lazy = HistoryMap(s, observed)                   # each one encoded when first asked for
    assert list(lazy) == list(many) and "nobody" not in lazy
    for k, oid in enumerate(observed.object_ids):
        mine = [i for i, r in enumerate(rows) if r[0] == oid]
        one = encode_ids(s, oid, np.array([rows[i][1] for i in mine]), [rows[i][2] for i in mine])
        for h in (many[oid], lazy[oid]):
            assert np.array_equal(one.times, h.times) and np.array_equal(one.values, h.values)
            assert (one.fixed, one.conflicts, one.counts, one.evidence) == (h.fixed, h.conflicts, h.counts, h.evidence)
            assert np.array_equal(one.untimed, h.untimed)


def test_an_import_extends_the_stored_arrays_as_a_scan_would_read_them(tmp_path):
    import numpy as np

    from linkkb.facts import observed as state
    from linkkb.ontology import write_jsonl

    w = TemporalHousehold(2, n_objects=5)
    obs, _, _ = w.sample()
    first, second = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    write_jsonl(first, obs[: len(obs) // 2])
    write_jsonl(second, obs[len(obs) // 2:] + [Observation.make("class=cup", "untimed-cup")])
    with KnowledgeBase(schema=w.schema, path=tmp_path / "kb") as kb:
        kb.import_file(first)
        kb.import_file(second)
        stored = state.load(kb.path, kb.data_version)
        scanned = state.scan(kb.facts)
    assert stored is not None and len(stored) == len(scanned) == len(obs) + 1
    a, b = stored.histories(w.schema), scanned.histories(w.schema)
    assert a.keys() == b.keys() and b["untimed-cup"].n_untimed == 1
    for oid in a:
        assert np.array_equal(a[oid].times, b[oid].times) and np.array_equal(a[oid].values, b[oid].values)


def test_the_immutable_table_of_all_objects_equals_each_objects_own(day):
    import numpy as np

    from linkkb.memory.objects import immutable_matrix, memory_of

    memory = memory_of(day)
    memory.refresh()
    table = immutable_matrix(day.schema, memory.observed)
    for oid, h in memory.histories.items():
        np.testing.assert_allclose(table[memory.observed.index[oid]], memory.immutable_all(h))
