"""The knowledge base: observing, reading back, SPARQL, predictions, asking reasoners, CLI."""

from __future__ import annotations

import itertools
import subprocess
import sys

import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.ontology import (DataFormatError, Observation, Query, QueryError, ReasonerError,
                             UnknownRoleError, UnknownValueError, write_jsonl)
from linkkb.ontology import namespaces as ns


# ---- observing and reading back ----------------------------------------------------------------
def test_rdf_model_exactly_as_architecture(kb):
    node = kb.observe({"class": "mug", "material": "glass", "color": ["clear", "blue"], "dampness": "soaked",
                       "location": "in sink"}, object_id=17, time="2026-12-12T10:00:00Z",
                       source="perception-3")[0]
    assert node.startswith(ns.OBS_PREFIX)
    rows = kb.sparql(f"SELECT ?p ?o WHERE {{ GRAPH <{ns.OBSERVED_GRAPH}> {{ <{node}> ?p ?o }} }}")
    got = {(r["p"], r["o"]) for r in rows}
    assert (ns.RDF_TYPE, ns.OBSERVATION) in got
    assert (ns.OF_OBJECT, ns.OBJECT_PREFIX + "17") in got
    assert (ns.role_iri("class"), ns.value_iri("class", "cup")) in got          # synonym resolved
    assert (ns.role_iri("color"), ns.value_iri("color", "clear")) in got
    assert (ns.role_iri("color"), ns.value_iri("color", "blue")) in got
    assert (ns.role_iri("dampness"), ns.value_iri("dampness", "wet")) in got
    assert (ns.PROV_GENERATED_BY, ns.RUN_PREFIX + "perception-3") in got
    import datetime as dt

    assert (ns.PROV_GENERATED_AT, dt.datetime(2026, 12, 12, 10, tzinfo=dt.timezone.utc)) in got   # typed, as stored
    typed = kb.sparql(f"ASK {{ <{node}> prov:generatedAtTime ?t FILTER(datatype(?t) = xsd:dateTime) }}")
    assert typed is True
    assert kb.sparql("ASK { ?s ?p ?o FILTER(isBlank(?s) || isBlank(?o)) }") is False


def test_unknown_role_and_value_name_nearest_and_write_nothing(kb):
    before = kb.stats().triples
    with pytest.raises(UnknownValueError, match="glas.*did you mean 'glass'"):
        kb.observe([{"class": "cup"}, {"class": "cup", "material": "glas"}])
    with pytest.raises(UnknownRoleError, match="materal.*did you mean 'material'"):
        kb.observe({"class": "cup", "materal": "glass"})
    with pytest.raises(DataFormatError, match="single-valued"):
        kb.observe({"class": ["cup", "bowl"]})
    assert kb.stats().triples == before


def test_latest_state_and_history(kb):
    assert len(kb.observations()) == 8
    latest = {o.object_id: o for o in kb.observations(latest=True)}
    assert len(latest) == 5
    assert latest["1"].values("location") == ["in_cabinet"]       # the cup moved from the sink
    assert [o.values("location")[0] for o in kb.history("1")] == ["in_sink", "in_cabinet"]
    node = kb.observe_change("1", {"location": "on_counter"}, time="2026-01-02T09:00:00Z")
    current = kb.observations("1", latest=True)[0]
    assert current.iri == node and current.values("location") == ["on_counter"]
    assert current.values("class") == ["cup"] and sorted(current.values("color")) == ["blue", "white"]
    assert len(kb.history("1")) == 3
    with pytest.raises(QueryError, match="not mutable"):
        kb.observe_change("1", {"class": "bowl"})


def test_dataset_is_observed_facts_only(kb):
    ds = kb.dataset()
    assert len(ds) == 8 and set(ds.object_ids) == {"1", "2", "3", "4", "5"}
    node = kb.observations()[0].iri
    kb.ask({"class": "cup"}, target="room", reasoner="prior", write=True, about=node)
    assert kb.stats().predictions > 0
    ds2 = kb.dataset()
    assert len(ds2) == 8 and all((a == b).all() for a, b in zip(ds.rows, ds2.rows))


def test_sparql_select_ask_construct(kb):
    rows = kb.sparql(f"SELECT ?room (COUNT(DISTINCT ?obj) AS ?n) WHERE {{ ?s lk:dampness <{ns.VAL}dampness/wet> ; "
                     "lk:room ?room ; lk:ofObject ?obj } GROUP BY ?room")
    assert rows.variables == ["room", "n"]
    assert {(r["room"], r["n"]) for r in rows} == {(ns.value_iri("room", "kitchen"), 3)}
    assert kb.sparql(f"ASK {{ ?s lk:class <{ns.VAL}class/sponge> }}") is True
    triples = kb.sparql("CONSTRUCT { ?s lk:class ?c } WHERE { ?s lk:class ?c }")
    assert len(triples) == 8 and all(p == ns.role_iri("class") for _, p, _ in triples)
    with pytest.raises(QueryError):
        kb.sparql("SELECT WHERE nonsense")


def test_write_predictions_and_retract(kb):
    from linkkb.ontology import Distribution

    about = kb.observations()[0].iri
    d = Distribution.from_scores(["room"], ["kitchen", "bathroom"], np.array([0.81, 0.19]), "my-reasoner")
    nodes = kb.write_predictions(about, d, run="my-run-7")
    preds = kb.predictions(about)
    assert [(p["values"], p["rank"]) for p in preds] == [([("room", "kitchen")], 1), ([("room", "bathroom")], 2)]
    assert preds[0]["probability"] == pytest.approx(0.81) and preds[0]["run"] == ns.RUN_PREFIX + "my-run-7"
    assert kb.sparql(f"ASK {{ GRAPH <{ns.PREDICTED_GRAPH}> {{ <{nodes[0]}> lk:probability ?p ; lk:role lk:room "
                     f"FILTER(datatype(?p) = xsd:double) }} }}") is True
    before = kb.stats()
    assert kb.retract(nodes[1]) > 0 and len(kb.predictions(about)) == 1
    kb.retract(about)                                             # takes its predictions with it
    after = kb.stats()
    assert after.observations == before.observations - 1 and after.predictions == 0
    with pytest.raises(QueryError, match="nothing to retract"):
        kb.retract(about)
    with pytest.raises(QueryError, match="not an observation"):
        kb.write_predictions("urn:linkkb:obs:nope", d)
    with pytest.raises(DataFormatError, match="not a valid absolute IRI"):
        kb.retract("urn:x> } ; DROP ALL ; <urn:y")
    with pytest.raises(DataFormatError, match="not a valid absolute IRI"):
        kb.observe(Observation.make({"class": "cup"}, iri="urn:bad iri"))


def test_stats_counts(kb):
    s = kb.stats()
    assert (s.observations, s.objects) == (8, 5)
    assert s.triples == s.observed_triples > 8 * 10 and s.predictions == 0
    per = {r.role: r for r in s.roles}
    assert per["class"].observations == 8 and per["class"].values_used == 3
    assert per["color"].values_used == 3 and per["temperature"].observations == 0


# ---- asking --------------------------------------------------------------------------------------
def brute_joint(observations, known: dict, targets: list[str]) -> dict:
    match = [o for o in observations if all(v in o.values(r) for r, v in known.items())]
    counts: dict = {}
    for o in match:
        for combo in itertools.product(*[o.values(t) for t in targets]):
            counts[combo] = counts.get(combo, 0) + 1
    total = len(match)
    return {k: v / total for k, v in counts.items()}


def test_ask_single_target(kb, count_reasoner, observations):
    d = kb.ask({"class": "cup", "material": "glass"}, target="location", reasoner="test-count")
    assert d.roles == ("location",) and d.reasoner == "test-count"
    assert d.top(2) == [("in_cabinet", pytest.approx(1 / 3)), ("in_sink", pytest.approx(1 / 3))] or \
        d["in_sink"] == pytest.approx(1 / 3)
    assert sum(d.probs) == pytest.approx(1.0)
    assert len(kb.ask({"class": "cup"}, target="location", reasoner="test-count", top_k=2)) == 2


def test_joint_targets_chain_rule_is_exact(kb, count_reasoner, observations):
    kb.reasoner("test-count")                   # trained first: training asks its own validation queries
    count_reasoner.calls = 0
    d = kb.ask({"class": "cup"}, target=["room", "location"], reasoner="test-count")
    assert count_reasoner.calls == 2                              # one batched call per chain step
    expected = brute_joint(observations, {"class": "cup"}, ["room", "location"])
    assert {v: pytest.approx(p) for v, p in expected.items()} == dict(d.top(100))
    assert d.roles == ("room", "location")
    about = kb.observations()[0].iri
    kb.ask({"class": "cup"}, target=["room", "location"], reasoner="test-count", write=True, about=about, top_k=3)
    preds = kb.predictions(about)
    assert len(preds) == 3 and [p["rank"] for p in preds] == [1, 2, 3]
    assert [tuple(v for _, v in p["values"]) for p in preds] == list(d.values[:3])


def test_soft_evidence_mixes_alternatives(kb, count_reasoner):
    soft = kb.ask({"material": {"glass": 0.75, "foam": 0.25}}, target="room", reasoner="test-count")
    glass = kb.ask({"material": "glass"}, target="room", reasoner="test-count")
    foam = kb.ask({"material": "foam"}, target="room", reasoner="test-count")
    for room in ("kitchen", "dining_room", "bathroom"):
        assert soft[room] == pytest.approx(0.75 * glass[room] + 0.25 * foam[room])


def test_ask_many_is_one_batched_call(kb, count_reasoner):
    kb.reasoner("test-count")
    count_reasoner.calls = 0
    queries = [({"class": c}, "room") for c in ("cup", "bowl", "sponge")] * 400
    answers = kb.ask_many(queries, reasoner="test-count")
    assert count_reasoner.calls == 1 and len(answers) == 1200
    assert answers[1]["kitchen"] == pytest.approx(0.5) and answers[1]["dining_room"] == pytest.approx(0.5)
    single = kb.ask({"class": "sponge"}, target="room", reasoner="test-count")
    assert dict(answers[2].top(20)) == pytest.approx(dict(single.top(20)))


def test_ask_errors(kb, count_reasoner):
    with pytest.raises(QueryError, match="also among the known"):
        kb.ask({"class": "cup", "room": "kitchen"}, target="room", reasoner="test-count")
    with pytest.raises(UnknownRoleError):
        kb.ask({"class": "cup"}, target="rooom", reasoner="test-count")
    with pytest.raises(UnknownValueError):
        kb.ask({"class": "cupp"}, target="room", reasoner="test-count")
    with pytest.raises(QueryError, match="twice"):
        kb.ask({"class": "cup"}, target=["room", "room"], reasoner="test-count")
    with pytest.raises(ReasonerError, match="unknown reasoner"):
        kb.ask({"class": "cup"}, target="room", reasoner="no-such-reasoner")
    with pytest.raises(QueryError, match="about"):
        kb.ask({"class": "cup"}, target="room", reasoner="test-count", write=True)
    # a multi-valued target may be known: the answer is a further value
    d = kb.ask({"class": "cup", "color": "white"}, target="color", reasoner="test-count")
    assert "white" not in d.values and d.best == "blue"


def test_train_cache_write_back_and_use(kb, count_reasoner, tmp_path):
    m1 = kb.reasoner("test-count")
    assert kb.reasoner("test-count") is m1                        # trained once, cached
    m2 = kb.train("test-count", seed=1)
    assert kb.reasoner("test-count") is m2
    about = kb.observations()[0].iri
    d = kb.ask({"class": "cup", "material": "glass"}, target="room", reasoner="test-count", write=True, about=about)
    preds = kb.predictions(about)
    assert len(preds) == len(d) and preds[0]["values"] == [("room", d.best)]
    run = preds[0]["run"]
    info = kb.sparql(f"SELECT ?r ?v ?h WHERE {{ <{run}> lk:reasoner ?r ; lk:reasonerVersion ?v ; lk:modelHash ?h }}")
    assert info[0]["r"] == "test-count" and len(info[0]["h"]) == 64
    evidence = {r["k"] for r in kb.sparql(f"SELECT ?k WHERE {{ <{run}> lk:known ?k }}")}
    assert evidence == {ns.value_iri("class", "cup"), ns.value_iri("material", "glass")}
    m2.save(tmp_path / "model")
    other = KnowledgeBase("link")
    other.observe({"class": "cup", "room": "garage"})
    other.use(tmp_path / "model")                                 # answers with the saved counts
    assert other.ask({"class": "cup"}, target="room", reasoner="test-count").best == "kitchen"


# ---- import / export / CLI -------------------------------------------------------------------------
def test_import_export_round_trip(kb, tmp_path):
    for fmt in ("jsonl", "nq", "ttl", "trig"):
        path = kb.export(tmp_path / f"out.{fmt}")
        again = KnowledgeBase("link")
        assert again.import_file(path) == 8
        got = sorted((o.object_id, o.time, o.pairs) for o in again.observations())
        want = sorted((o.object_id, o.time, o.pairs) for o in kb.observations())
        assert got == want, fmt


def test_failed_import_leaves_kb_unchanged(kb, tmp_path):
    good = [Observation.make({"class": "cup", "room": "kitchen"}, object_id=i) for i in range(50)]
    bad = good[:25] + [Observation.make({"class": "cup", "room": "moon base"}, object_id=99)] + good[25:]
    write_jsonl(tmp_path / "bad.jsonl", bad)
    before_count, before = kb.stats().triples, sorted(map(str, kb.sparql("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }")))
    with pytest.raises(UnknownValueError, match="moon base"):
        kb.import_file(tmp_path / "bad.jsonl")
    assert kb.stats().triples == before_count
    assert sorted(map(str, kb.sparql("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }"))) == before


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "linkkb.app.cli", *args], capture_output=True, text=True, timeout=120)


def test_cli_import_export_sparql_stats(tmp_path, observations):
    write_jsonl(tmp_path / "obs.jsonl", observations)
    kb_dir = tmp_path / "kb"
    r = run_cli("import", str(tmp_path / "obs.jsonl"), "--kb", str(kb_dir))
    assert r.returncode == 0, r.stderr
    assert "imported" in r.stdout and " 8 " in r.stdout
    r = run_cli("stats", "--kb", str(kb_dir))
    assert r.returncode == 0 and "observations" in r.stdout and "values used" in r.stdout
    r = run_cli("sparql", "SELECT ?c (COUNT(?s) AS ?n) WHERE { ?s lk:class ?c } GROUP BY ?c ORDER BY ?c",
                "--kb", str(kb_dir))
    assert r.returncode == 0, r.stderr
    assert "val:class/cup" in r.stdout and "4" in r.stdout
    r = run_cli("export", str(tmp_path / "out.nq"), "--kb", str(kb_dir))
    assert r.returncode == 0 and (tmp_path / "out.nq").read_text().count(ns.OBSERVATION) == 8
    r = run_cli("import", str(tmp_path / "nope.jsonl"), "--kb", str(kb_dir))
    assert r.returncode == 2 and "no such data file" in r.stderr
    for cmd in ("import", "export", "sparql", "stats"):
        assert run_cli(cmd, "--help").returncode == 0
    r = run_cli("stats")                                          # default: the built-in world, in memory
    assert r.returncode == 0, r.stderr
    assert "household" in r.stdout or "observations" in r.stdout
    r = run_cli("stats", "--kb", str(kb_dir), "--data", str(tmp_path / "obs.jsonl"))
    assert r.returncode == 2 and "not both" in r.stderr
