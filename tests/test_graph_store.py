"""``/store`` beyond the W3C suite (``test_w3c_graph_store.py``): writes are checked SPARQL updates
(a write that leaves an observation invalid, or puts observation facts outside the observed graph,
changes nothing), writes need ``--allow-updates``, the KB's own graphs are guarded, and bad requests
get one clear error naming the field. The app runs in-process on a real Oxigraph store."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from linkkb import KnowledgeBase
from linkkb.app.service import create_app
from linkkb.ontology import namespaces as ns
from conftest import make_observations

TOKEN = {"Authorization": "Bearer t"}
TURTLE = {**TOKEN, "Content-Type": "text/turtle"}
OBS = {"graph": ns.OBSERVED_GRAPH}


def _snapshot(kb):
    return sorted(map(str, kb.sparql("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }", terms=True)))


@pytest.fixture
def served():
    kb = KnowledgeBase("link")
    kb.observe(make_observations())
    with TestClient(create_app(kb, token="t", allow_updates=True, reasoner="cooccur")) as client:
        yield kb, client


def _cup(kb):
    return next(o for o in kb.observations() if dict(o.pairs)["class"] == "cup")


def test_an_observation_posted_to_the_observed_graph_is_validated(served):
    kb, c = served
    cup, before, version = _cup(kb), _snapshot(kb), kb.data_version
    second = f"<{cup.iri}> <{ns.LK}class> <{ns.VAL}class/bowl> ."
    unknown = f"<{cup.iri}> <{ns.LK}material> <{ns.VAL}material/unobtainium> ."
    for body, problem in ((second, "single-valued role"), (unknown, "not a value of that role")):
        r = c.post("/store", params=OBS, content=body, headers=TURTLE)
        assert r.status_code == 400 and problem in r.json()["error"] and "nothing changed" in r.json()["error"]
        assert _snapshot(kb) == before and kb.data_version == version
    new = (f"<urn:linkkb:obs:gsp> a <{ns.OBSERVATION}> ; <{ns.LK}class> <{ns.VAL}class/bowl> ; "
           f"<{ns.PROV_GENERATED_AT}> \"2026-12-12T10:00:00Z\"^^<{ns.XSD}dateTime> .")
    assert c.post("/store", params=OBS, content=new, headers=TURTLE).status_code == 204
    assert kb.data_version != version and len(kb) == len(make_observations()) + 1
    assert any(o.iri == "urn:linkkb:obs:gsp" and dict(o.pairs)["class"] == "bowl" for o in kb.observations())


@pytest.mark.parametrize("where", [{"default": ""}, {"graph": "http://example.org/elsewhere"}])
def test_observation_facts_outside_the_observed_graph_are_refused(served, where):
    kb, c = served
    cup, before = _cup(kb), _snapshot(kb)
    body = f"<urn:test:fine> <urn:test:p> 1 . <{cup.iri}> <{ns.LK}class> <{ns.VAL}class/bowl> ."
    for method in ("POST", "PUT"):
        r = c.request(method, "/store", params=where, content=body, headers=TURTLE)
        assert r.status_code == 400 and f"GRAPH <{ns.OBSERVED_GRAPH}>" in r.json()["error"], r.text
        assert _snapshot(kb) == before                              # nothing half-written
    assert len(kb.sparql(f"SELECT ?c WHERE {{ <{cup.iri}> lk:class ?c }}").tuples()) == 1


def test_the_kb_graphs_are_guarded(served):
    kb, c = served
    before = _snapshot(kb)
    for method in ("PUT", "DELETE"):
        r = c.request(method, "/store", params=OBS, content=b"", headers=TURTLE)
        assert r.status_code == 403 and "--allow-drop-all" in r.json()["error"]
        r = c.request(method, "/store", params={"graph": ns.PREDICTED_GRAPH}, content=b"", headers=TURTLE)
        assert r.status_code == 403 and "written by the KB itself" in r.json()["error"]
    assert _snapshot(kb) == before


def test_writes_need_allow_updates_and_reads_do_not():
    kb = KnowledgeBase("link")
    kb.observe(make_observations())
    with TestClient(create_app(kb, reasoner="cooccur")) as c:
        for method in ("PUT", "POST", "DELETE"):
            r = c.request(method, "/store?default", content=b"<urn:a> <urn:b> <urn:c> .",
                          headers={"Content-Type": "text/turtle"})
            assert r.status_code == 403 and "--allow-updates" in r.json()["error"]
        r = c.get("/store", params=OBS, headers={"Accept": "application/n-triples"})
        assert r.status_code == 200 and r.headers["content-type"].startswith("application/n-triples")
        assert r.text.count(f"<{ns.OBSERVATION}>") == len(make_observations())
        assert c.head("/store", params=OBS).status_code == 200


def test_reads_negotiate_and_name_what_is_wrong(served):
    kb, c = served
    r = c.get("/store", params=OBS, headers={**TOKEN, "Accept": "application/json"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/ld+json")
    assert c.get("/store", params=OBS, headers={**TOKEN, "Accept": "text/html"}).status_code == 406
    cases = [("/store", {}, 400, "graph"), ("/store", {"graph": "relative"}, 400, "graph"),
             ("/store?default&graph=urn:x", {}, 400, "graph"), ("/store", {"graf": "urn:x"}, 400, "graf"),
             ("/store", {"graph": "urn:test:none"}, 404, "graph")]
    for path, params, status, field in cases:
        r = c.get(path, params=params, headers=TOKEN)
        assert (r.status_code, r.json()["field"]) == (status, field), (path, params, r.text)


def test_bodies_are_read_strictly(served):
    kb, c = served
    before = _snapshot(kb)
    where = {"graph": "http://example.org/g"}
    r = c.put("/store", params=where, content=b"<urn:a> <urn:b> .", headers=TURTLE)
    assert r.status_code == 400 and "not valid text/turtle" in r.json()["error"]
    r = c.put("/store", params=where, content=b"<urn:a> <urn:b> <urn:c> .", headers={**TOKEN, "Content-Type": "text/html"})
    assert r.status_code == 415 and "text/turtle" in r.json()["error"]
    r = c.put("/store", params=where, content=b"<urn:a> <urn:b> <urn:c> <urn:g> .",
              headers={**TOKEN, "Content-Type": "application/n-quads"})
    assert r.status_code == 400 and "one graph" in r.json()["error"]
    r = c.put("/store", params=where, content=b"<urn:a> <urn:b> <urn:c> .",
              headers={**TOKEN, "Content-Type": "text/turtle; charset=latin-1"})
    assert r.status_code == 400 and r.json()["field"] == "content-type"
    assert _snapshot(kb) == before
