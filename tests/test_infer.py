"""Write-back: kb.infer batches, PROV-O provenance with one model hash, replacement on rerun,
observed facts win, predictions never become training data; SPARQL over predictions and inline."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.ontology import QueryError
from linkkb.reasoners.base import WEIGHTS_FILE, model_hash
from linkkb.reasoners.loading import load_model


def _runs(kb):
    return kb.sparql("""SELECT ?run ?r ?v ?h ?obs ?t WHERE { GRAPH <urn:linkkb:predicted> {
        ?run a lk:Run ; lk:reasoner ?r ; lk:reasonerVersion ?v ; lk:modelHash ?h ; prov:used ?obs ;
             prov:startedAtTime ?t } }""")


def test_infer_writes_predictions_with_provenance(kb, count_reasoner):
    model = kb.train("test-count")
    report = kb.infer(roles=["cleanliness"], reasoner="test-count", top_k=3, batch_size=2)
    # 5 objects, latest state each; no observation holds cleanliness, so the counts are uniform over
    # its 3 values and top_k=3 writes all three for each object
    assert (report.written, report.predictions, report.skipped_observed) == (5, 15, 0)
    runs = _runs(kb)
    assert len(runs) == 5 and {r["r"] for r in runs} == {"test-count"}
    assert {r["h"] for r in runs} == {model_hash(model)}
    evidence = kb.sparql("SELECT (COUNT(?k) AS ?n) WHERE { GRAPH <urn:linkkb:predicted> { ?run lk:known ?k } }")
    assert evidence[0]["n"] > 0


def test_observed_roles_are_never_predicted_and_win(kb, count_reasoner):
    kb.train("test-count")
    report = kb.infer(roles=["location", "room"], reasoner="test-count")
    assert report.written == 0 and report.skipped_observed == 10      # every object has both observed
    cur = kb.current("1", "location")
    assert cur.source == "observed" and cur.values == (("in_cabinet", 1.0),)


def test_rerun_replaces_earlier_predictions(count_reasoner):
    kb = KnowledgeBase("link")
    kb.observe([{"class": "cup", "material": "glass", "room": "kitchen"},
                {"class": "cup", "material": "plastic", "room": "kitchen", "location": "in_sink"}], object_id=None)
    kb.observe({"class": "cup", "material": "glass", "location": "in_cabinet", "room": "kitchen"}, object_id="b")
    kb.observe({"class": "cup", "material": "glass"}, object_id="a")
    kb.train("test-count")
    first = kb.infer(objects=["a"], roles="location", reasoner="test-count")
    n1 = len(kb.predictions())
    second = kb.infer(objects=["a"], roles="location", reasoner="test-count")
    assert len(kb.predictions()) == n1 and second.replaced == n1
    assert not set(first.runs) & {p["run"] for p in kb.predictions()}
    # a new observation of the object: predictions about the older one are replaced too
    kb.observe_change("a", {"room": "kitchen"})
    kb.infer(objects=["a"], roles="location", reasoner="test-count")
    assert len(kb.predictions()) == n1
    # once the location is observed, the observation wins over the stored predictions
    kb.observe_change("a", {"location": "in_cabinet"})
    assert kb.current("a", "location").source == "observed"


def test_current_reads_latest_predictions(count_reasoner):
    kb = KnowledgeBase("link")
    kb.observe({"class": "cup", "location": "in_sink", "room": "kitchen"}, object_id="x")
    kb.observe({"class": "cup"}, object_id="y")
    kb.train("test-count")
    kb.infer(objects=["y"], roles="location", reasoner="test-count")
    cur = kb.current("y", "location")
    assert cur.source == "predicted" and cur.values[0] == ("in_sink", 1.0) and cur.reasoner == "test-count"
    assert kb.current("y", "dampness").source == "unknown"


def test_predictions_are_never_training_data(kb, count_reasoner):
    kb.train("test-count")
    before = kb.dataset()
    kb.infer(roles=["dampness", "cleanliness", "temperature"], reasoner="test-count")
    assert len(kb.predictions()) > 0
    after = kb.dataset()
    assert len(after) == len(before)
    assert all(np.array_equal(a, b) for a, b in zip(before.rows, after.rows))
    retrained = kb.train("test-count")
    assert sorted(sorted(r) for r in retrained.rows) == sorted(sorted(r.tolist()) for r in before.rows)


def test_infer_unknown_object_is_refused(kb, count_reasoner):
    with pytest.raises(QueryError, match="nope"):
        kb.infer(objects=["nope"], roles="location", reasoner="test-count")


def test_one_model_hash_definition(tmp_path, count_reasoner):
    kb = KnowledgeBase("link")
    kb.observe({"class": "cup", "location": "in_sink"})
    model = kb.train("test-count")
    folder = model.save(tmp_path / "m")
    file_hash = hashlib.sha256((folder / WEIGHTS_FILE).read_bytes()).hexdigest()
    assert model_hash(model) == file_hash == model_hash(load_model(folder, kb.schema))
    kb2 = KnowledgeBase("link")
    kb2.observe({"class": "cup"}, object_id="o")
    kb2.use(folder)
    r = kb2.infer(roles="location", reasoner="test-count")
    assert r.model_hash == file_hash


def test_sparql_filters_predictions_by_probability(count_reasoner):
    kb = KnowledgeBase("link")
    kb.observe([{"class": "cup", "location": "in_sink"}, {"class": "cup", "location": "in_sink"},
                {"class": "cup", "location": "in_cabinet"}])
    kb.observe({"class": "cup"}, object_id="q")
    kb.train("test-count")
    kb.infer(objects=["q"], roles="location", reasoner="test-count")
    rows = kb.sparql("""
        SELECT ?object ?where ?p WHERE {
          ?pred a lk:Prediction ; lk:about ?obs ; lk:role lk:location ; lk:value ?where ; lk:probability ?p .
          ?obs lk:ofObject ?object .
          FILTER (?p > 0.5) } ORDER BY DESC(?p)""")
    assert [(r["where"].rsplit("/", 1)[-1], round(r["p"], 3)) for r in rows] == [("in_sink", 0.667)]


@pytest.mark.parametrize("store", ["oxigraph", "memory"])
def test_sparql_calls_a_reasoner_inline(store, count_reasoner):
    kb = KnowledgeBase("link", store=store)
    kb.observe([{"class": "cup", "location": "in_sink"}, {"class": "cup", "location": "in_sink"},
                {"class": "bowl", "location": "in_cabinet"}])
    kb.observe({"class": "cup"}, object_id="q")
    kb.train("test-count")
    rows = kb.sparql("""
        SELECT ?obs ?where ?p WHERE {
          ?obs lk:ofObject <urn:linkkb:object:q> .
          BIND (lk:predict(?obs, lk:location) AS ?where)
          BIND (lk:probability(?obs, lk:location, ?where) AS ?p) }""", reasoner="test-count")
    assert len(rows) == 1
    assert rows[0]["where"].endswith("/location/in_sink") and rows[0]["p"] == pytest.approx(1.0)
