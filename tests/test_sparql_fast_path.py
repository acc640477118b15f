"""The short paths of ``linkkb serve``: ``/sparql`` handled past FastAPI's routing (the token, payload,
CORS, metrics and access log still apply), a one-pattern query with a small LIMIT answered where it
arrives, a small answer from the pool handed over whole, and small ask batches answered on the event
loop when their model is in memory, and a simple ``/ask`` handled past FastAPI's routing: each answers
exactly what the long path answers, errors included."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from linkkb import KnowledgeBase
from linkkb.app.service import create_app
from linkkb.ontology import Query
from linkkb.sparql.streaming import SCAN_LIMIT, bounded_scan
from conftest import make_observations

JSON = {"Accept": "application/sparql-results+json"}


@pytest.mark.parametrize("query, bounded", [
    ("SELECT ?o WHERE { ?s ?p ?o } LIMIT 5", True),
    ("PREFIX lk: <https://w3id.org/linkkb/ontology#>\nSELECT * { ?s lk:class ?o . } limit 10", True),
    ('SELECT ?s WHERE { ?s <http://x> "a } b"@en } LIMIT 3 # a comment', True),
    ("SELECT ?s WHERE { ?s a lk:Observation } LIMIT 10", True),
    (f"SELECT ?o WHERE {{ ?s ?p ?o }} LIMIT {SCAN_LIMIT + 1}", False),
    ("SELECT ?o WHERE { ?s ?p ?o }", False),
    ("SELECT DISTINCT ?o WHERE { ?s ?p ?o } LIMIT 5", False),
    ("SELECT ?o WHERE { ?s ?p ?o . ?o ?q ?r } LIMIT 5", False),
    ("SELECT ?o WHERE { ?s ?p ?o ; ?q ?r } LIMIT 5", False),
    ("SELECT ?o WHERE { ?s ?p ?o FILTER(?o > 1) } LIMIT 5", False),
    ("SELECT ?o WHERE { ?s <urn:p>/<urn:q> ?o } LIMIT 5", False),
    ("SELECT ?o WHERE { ?s ?p ?o } ORDER BY ?o LIMIT 5", False),
    ("SELECT ?o WHERE { ?s ?p ?o } LIMIT 5 OFFSET 100000", False),
    ("SELECT ?o WHERE { GRAPH ?g { ?s ?p ?o } } LIMIT 5", False),
    ("SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o } LIMIT 5", False),
    ("SELECT ?o WHERE { ?s ?p ?o } # LIMIT 5", False),
    ("SELECT ?o FROM <urn:g> WHERE { ?s ?p ?o } LIMIT 5", False),
    ("ASK { ?s ?p ?o }", False),
])
def test_bounded_scans_are_one_pattern_with_a_small_limit(query, bounded):
    assert bounded_scan(query) is bounded


@pytest.fixture
def served():
    kb = KnowledgeBase("link")
    kb.observe(make_observations())
    with TestClient(create_app(kb, token="t", reasoner="cooccur", cors=("https://ui.example",))) as client:
        yield kb, client


def _rows(r):
    return sorted(str(b) for b in r.json()["results"]["bindings"])


def test_answered_here_or_by_the_pool_the_answer_is_the_same(served):
    kb, c = served
    auth = {"Authorization": "Bearer t", **JSON}
    here = c.get("/sparql", params={"query": "SELECT ?s ?o WHERE { ?s lk:class ?o } LIMIT 1000"}, headers=auth)
    pooled = c.get("/sparql", params={"query": "SELECT ?s ?o WHERE { ?s lk:class ?o FILTER(true) } LIMIT 1000"},
                   headers=auth)
    assert here.status_code == pooled.status_code == 200
    assert _rows(here) == _rows(pooled) and len(_rows(here)) == len(make_observations())
    for r in (here, pooled):                           # whole answers: a length, not a chunked stream
        assert r.headers["content-type"].startswith("application/sparql-results+json")
        assert int(r.headers["content-length"]) == len(r.content)


def test_the_short_sparql_path_keeps_the_guards(served):
    kb, c = served
    q = {"query": "SELECT ?o WHERE { ?s ?p ?o } LIMIT 5"}
    r = c.get("/sparql", params=q)
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    r = c.get("/sparql", params=q, headers={"Authorization": "Bearer t", "Origin": "https://ui.example"})
    assert r.status_code == 200 and r.headers["access-control-allow-origin"] == "https://ui.example"
    r = c.head("/sparql", params=q, headers={"Authorization": "Bearer t"})
    assert r.status_code == 200 and r.content == b""
    r = c.put("/sparql", params=q, headers={"Authorization": "Bearer t"})
    assert r.status_code == 405 and "GET" in r.headers["allow"] and "POST" in r.headers["allow"]
    r = c.post("/sparql", content=b"SELECT nonsense", headers={"Authorization": "Bearer t",
                                                               "Content-Type": "application/sparql-query"})
    assert r.status_code == 400 and r.json()["field"] == "query"
    metrics = c.get("/metrics", headers={"Authorization": "Bearer t"}).text
    assert 'path="/sparql"' in metrics


def test_asks_answered_on_the_loop_match_ask_many(served):
    kb, c = served
    auth = {"Authorization": "Bearer t"}
    asks = [({"class": "cup"}, "location"), ({"material": "glass"}, "class"), ({}, "room")]
    got = [c.post("/ask", json={"known": k, "target": t, "reasoner": "cooccur", "top_k": 5}, headers=auth).json()
           for k, t in asks]
    assert kb.models.ready("cooccur")                  # trained by the first ask: later ones answer here
    for (k, t), answer in zip(asks, got):
        d = kb.ask_many([Query.make(k, t)], reasoner="cooccur", top_k=5)[0]
        assert answer["values"] == list(d.values) and answer["probabilities"] == [float(p) for p in d.probs]


ROUTE_ONLY = "application/x.linkkb-test+json"     # JSON to FastAPI, not a type the short /ask path takes


@pytest.mark.parametrize("body", [
    b'{"known": {"class": "cup"}, "target": "location", "top_k": 3}',
    b'{"known": {"class": ["cup"], "material": "glass"}, "target": "room", "reasoner": "cooccur", "top_k": null}',
    b'{"known": {"class": "cup"}, "target": ["room", "location"]}',          # joint: the route answers it
    b'{"known": {"class": {"cup": 0.5, "bowl": 0.5}}, "target": "room"}',     # soft: the route answers it
    b'{"known": {"class": "cupp"}, "target": "room"}',                       # unknown value: 422 naming it
    b'{"known": {"class": "cup"}, "target": "room", "top_k": NaN}',
    b'{"known": {"class": "cup"}, "target": "room", "colour": 1}',
    b'{"known": {"class": "cup"}}',
    b'{"known": {"class": "cup"}, "target": "room", "top_k": 0}',
    b'[1, 2]', b'{"known": ', b'',
])
def test_the_short_ask_path_answers_what_the_route_answers(served, body):
    kb, c = served
    auth = {"Authorization": "Bearer t"}
    short = c.post("/ask", content=body, headers={**auth, "Content-Type": "application/json"})
    route = c.post("/ask", content=body, headers={**auth, "Content-Type": ROUTE_ONLY})
    assert (short.status_code, short.json()) == (route.status_code, route.json())
    assert short.status_code in (200, 422)


def test_the_short_ask_path_keeps_the_guards(served):
    kb, c = served
    body = {"known": {"class": "cup"}, "target": "room"}
    assert c.post("/ask", json=body).status_code == 401
    assert c.post("/ask", json=body, headers={"Authorization": "Bearer t"}).status_code == 200
    metrics = c.get("/metrics", headers={"Authorization": "Bearer t"}).text
    assert 'path="/ask"' in metrics
