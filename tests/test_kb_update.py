"""``KnowledgeBase.update``: the one way users change the KB with SPARQL (the service and
``linkkb sparql --update`` use it). Tried on a staged copy first: an update that leaves an observation
invalid under the schema changes nothing; LOAD / SERVICE need allow_network; a change of the observed
facts gives a new data version, so stored models become stale."""

from __future__ import annotations

import subprocess
import sys

import pytest

from linkkb import KnowledgeBase
from linkkb.ontology import QueryError
from linkkb.ontology import namespaces as ns
from linkkb.sparql.update import with_using
from conftest import make_observations

OBS = f"<{ns.OBSERVED_GRAPH}>"


def _wet_cup(kb):
    """An observation of a wet cup (whatever order the store lists them in)."""
    return next(o for o in kb.observations() if dict(o.pairs)["class"] == "cup" and dict(o.pairs)["dampness"] == "wet")


def _snapshot(kb):
    return sorted(map(str, kb.sparql("CONSTRUCT { ?s ?p ?o } WHERE { GRAPH ?g { ?s ?p ?o } }", terms=True)))


@pytest.fixture(params=["oxigraph", "memory"])
def local_kb(request):
    kb = KnowledgeBase("link", store=request.param)
    kb.observe(make_observations())
    return kb


@pytest.mark.parametrize("update, problem", [
    (f"INSERT {{ GRAPH {OBS} {{ ?s lk:class <{ns.VAL}class/bowl> }} }} WHERE {{ GRAPH {OBS} {{ ?s a lk:Observation }} }}",
     "single-valued role"),
    (f"INSERT {{ GRAPH {OBS} {{ ?s lk:room <{ns.VAL}class/cup> }} }} WHERE {{ GRAPH {OBS} {{ ?s a lk:Observation }} }}",
     "not a value of that role"),
    (f"INSERT {{ GRAPH {OBS} {{ ?s lk:material <{ns.VAL}material/unobtainium> }} }} WHERE "
     f"{{ GRAPH {OBS} {{ ?s a lk:Observation }} }}", "not a value of that role"),
    (f"DELETE WHERE {{ GRAPH {OBS} {{ ?s a lk:Observation }} }}", "no longer an lk:Observation"),
    (f"DELETE {{ GRAPH {OBS} {{ ?s prov:generatedAtTime ?t }} }} INSERT {{ GRAPH {OBS} {{ ?s prov:generatedAtTime "
     f"'garbage' }} }} WHERE {{ GRAPH {OBS} {{ ?s prov:generatedAtTime ?t }} }}", "'garbage' is not an ISO-8601 time"),
    (f"DELETE {{ GRAPH {OBS} {{ ?s prov:generatedAtTime ?t }} }} INSERT {{ GRAPH {OBS} {{ ?s prov:generatedAtTime "
     f"'3000-99-99T00:00:00Z'^^xsd:dateTime }} }} WHERE {{ GRAPH {OBS} {{ ?s prov:generatedAtTime ?t }} }}",
     "is not an ISO-8601 time"),
    (f"INSERT {{ GRAPH {OBS} {{ ?s prov:generatedAtTime '2027-01-01T00:00:00Z'^^xsd:dateTime }} }} "
     f"WHERE {{ GRAPH {OBS} {{ ?s a lk:Observation }} }}", "2 prov:generatedAtTime values"),
    (f"INSERT DATA {{ GRAPH {OBS} {{ <urn:linkkb:obs:bare> a lk:Observation }} }}", "with no role facts"),
    (f"DELETE {{ GRAPH {OBS} {{ ?s ?p ?v }} }} WHERE {{ GRAPH {OBS} {{ ?s a lk:Observation ; ?p ?v "
     f"FILTER(STRSTARTS(STR(?v), '{ns.VAL}')) }} }}", "with no role facts"),
])
def test_an_update_leaving_an_observation_invalid_changes_nothing(local_kb, update, problem):
    before, version = _snapshot(local_kb), local_kb.data_version
    with pytest.raises(QueryError, match=problem) as e:
        local_kb.update(update)
    assert "nothing changed" in str(e.value)
    assert _snapshot(local_kb) == before and local_kb.data_version == version


def test_a_valid_update_is_made_and_changes_the_data_version(local_kb):
    first = _wet_cup(local_kb)
    version = local_kb.data_version
    added = local_kb.update(f"DELETE {{ GRAPH {OBS} {{ <{first.iri}> lk:location ?l }} }} "
                            f"INSERT {{ GRAPH {OBS} {{ <{first.iri}> lk:location <{ns.VAL}location/on_counter> }} }} "
                            f"WHERE {{ GRAPH {OBS} {{ <{first.iri}> lk:location ?l }} }}")
    assert added == 2 and local_kb.data_version != version
    assert dict(next(o for o in local_kb.observations() if o.iri == first.iri).pairs)["location"] == "on_counter"
    version = local_kb.data_version
    assert local_kb.update("INSERT DATA { GRAPH <urn:test:other> { <urn:a> <urn:b> 'c' } }") == 0
    assert local_kb.data_version == version                # no observed fact changed
    assert local_kb.sparql("ASK { GRAPH <urn:test:other> { <urn:a> <urn:b> 'c' } }")


@pytest.mark.parametrize("graph", [None, "urn:test:elsewhere"])
def test_observation_facts_outside_the_observed_graph_are_refused(local_kb, graph):
    """Queries read the union of the graphs: a second class written into the default graph (an update
    without GRAPH) or another graph would reach SPARQL unchecked, so the update is refused whole."""
    def data(triples: str) -> str:
        return f"INSERT DATA {{ {triples} }}" if graph is None else f"INSERT DATA {{ GRAPH <{graph}> {{ {triples} }} }}"

    if graph is None and type(local_kb.store).__name__ == "MemoryStore":
        pytest.skip("rdflib's Dataset cannot INSERT DATA into its default graph (ValueError inside rdflib)")
    cup = _wet_cup(local_kb)
    before, version = _snapshot(local_kb), local_kb.data_version
    bowl = f"<{cup.iri}> lk:class <{ns.VAL}class/bowl>"
    fine = "<urn:test:fine> <urn:test:p> 1"
    for update in (data(bowl), data(f"<urn:test:new> a lk:Observation ; lk:class <{ns.VAL}class/cup>"),
                   data(fine) + " ; " + data(bowl)):
        with pytest.raises(QueryError, match="outside the observed graph") as e:
            local_kb.update(update)
        assert f"GRAPH <{ns.OBSERVED_GRAPH}>" in str(e.value) and "nothing changed" in str(e.value)
        assert _snapshot(local_kb) == before and local_kb.data_version == version
        assert local_kb.sparql(f"ASK {{ {fine} }}") is False                  # not in the default graph either
    assert len(local_kb.sparql(f"SELECT ?c WHERE {{ <{cup.iri}> lk:class ?c }}").tuples()) == 1
    assert local_kb.update(data(fine)) == 0
    assert local_kb.sparql(f"ASK {{ {fine} }}") is True                       # other triples may go there


def test_network_access_needs_allow_network(local_kb):
    for update in ("LOAD <http://127.0.0.1:9/data.ttl>",
                   "INSERT { ?s ?p ?o } WHERE { SERVICE <http://127.0.0.1:9/sparql> { ?s ?p ?o } }"):
        with pytest.raises(QueryError, match="reaches the network"):
            local_kb.update(update)
    with pytest.raises(QueryError, match="update failed|LOAD|load|connect|refused|error"):
        local_kb.update("LOAD <http://127.0.0.1:9/data.ttl>", allow_network=True)    # tried, and it fails


def test_stored_models_go_stale(tmp_path):
    with KnowledgeBase("link", path=tmp_path / "kb") as kb:
        kb.observe(make_observations())
        kb.train("cooccur")
        assert kb.model_status("cooccur")["stale"] is False
        first = _wet_cup(kb).iri
        kb.update(f"DELETE DATA {{ GRAPH {OBS} {{ <{first}> lk:dampness <{ns.VAL}dampness/wet> }} }}")
        assert kb.model_status("cooccur")["stale"] is True
    with KnowledgeBase(path=tmp_path / "kb", read_only=True) as again:      # the new version is on disk
        assert again.model_status("cooccur")["stale"] is True


def test_the_protocol_update_dataset():
    assert with_using("INSERT { ?s a <urn:t> } WHERE { ?s ?p ?o }", ["urn:g"], ["urn:n"]) == \
        "INSERT { ?s a <urn:t> } USING <urn:g> USING NAMED <urn:n> WHERE { ?s ?p ?o }"
    text = "DELETE WHERE { ?s ?p ?o } ; INSERT { ?s a <urn:t> } WHERE { { SELECT ?s WHERE { ?s ?p ?o } } }"
    assert with_using(text, ["urn:g"]).count("USING") == 1                # not in DELETE WHERE nor the subquery
    assert with_using('INSERT { ?s <urn:p> "WHERE" } WHERE { ?s ?p ?o }', ["urn:g"]).count("USING") == 1
    with pytest.raises(QueryError, match="own dataset"):
        with_using("WITH <urn:x> DELETE { ?s ?p ?o } WHERE { ?s ?p ?o }", ["urn:g"])
    with pytest.raises(QueryError, match="not an absolute IRI"):
        with_using("INSERT { ?s a <urn:t> } WHERE { ?s ?p ?o }", ["not an iri"])


def test_a_remote_store_takes_updates_tried_on_a_local_copy_first(sparql_server):
    kb = KnowledgeBase("link", store="sparql", endpoint=sparql_server + "/query")
    fact = "GRAPH <urn:test:kb-update> { <urn:a> <urn:b> <urn:c> }"
    try:
        assert kb.update(f"INSERT DATA {{ {fact} }}") == 0                    # no observed fact changed
        assert kb.sparql(f"ASK {{ {fact} }}") is True
    finally:
        kb.update(f"DELETE DATA {{ {fact} }}")
    assert kb.sparql(f"ASK {{ {fact} }}") is False
    kb.close()


def test_linkkb_sparql_update(tmp_path):
    with KnowledgeBase("link", path=tmp_path / "kb") as kb:
        kb.observe(make_observations())
        first = _wet_cup(kb).iri

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "linkkb.app.cli", "sparql", *args, "--kb", str(tmp_path / "kb")],
                              capture_output=True, timeout=120, text=True)

    bad = cli("--update", f"INSERT DATA {{ GRAPH {OBS} {{ <{first}> lk:class <{ns.VAL}class/bowl> }} }}")
    assert bad.returncode != 0 and "single-valued" in bad.stderr
    assert cli("--update", "LOAD <http://127.0.0.1:9/x>").stderr.count("--allow-network") == 1
    good = cli("--update", f"DELETE DATA {{ GRAPH {OBS} {{ <{first}> lk:dampness <{ns.VAL}dampness/wet> }} }}")
    assert good.returncode == 0 and "1 observed facts" in good.stderr
    assert cli("INSERT DATA { <urn:a> <urn:b> <urn:c> }").returncode != 0          # a query never updates
