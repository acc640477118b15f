"""The HTTP service: a real ``linkkb serve`` subprocess on loopback driven by real httpx clients
(concurrent writers and readers, auth, limits, bad bodies, SPARQL protocol, models)."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import httpx
import pytest

from linkkb import KnowledgeBase
from conftest import make_observations, serve_kb
from servers import AUTH, TOKEN

MAX_BODY = 200_000


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    folder = tmp_path_factory.mktemp("served") / "kb"
    with serve_kb(folder, "--token", TOKEN, "--reasoner", "cooccur", "--max-body", str(MAX_BODY)) as (base, _), \
            httpx.Client(base_url=base, headers=AUTH, timeout=30) as client:
        yield client, folder


def test_health_openapi_reasoners_metrics(server):
    client, _ = server
    assert httpx.get(str(client.base_url) + "/health").json()["status"] == "ok"     # no token needed
    spec = client.get("/openapi.json").json()
    assert {"/ask", "/observations", "/search", "/sparql", "/train", "/reload", "/metrics"} <= set(spec["paths"])
    names = {r["name"] for r in client.get("/reasoners").json()}
    assert {"link-ar", "link-ae", "cooccur"} <= names
    client.post("/ask", json={"known": {"class": "cup"}, "target": "room"})
    text = client.get("/metrics").text
    assert 'linkkb_requests_total{path="/ask",status="200"}' in text and "linkkb_observations " in text


def test_token_required(server):
    client, _ = server
    base = str(client.base_url)
    r = httpx.post(base + "/ask", json={"known": {"class": "cup"}, "target": "room"})
    assert r.status_code == 401 and "token" in r.json()["error"]
    r = httpx.get(base + "/observations", headers={"Authorization": "Bearer wrong"})
    assert r.status_code == 401


def test_ask_search_and_write_back(server):
    client, _ = server
    r = client.post("/ask", json={"known": {"class": "cup", "material": "glass"}, "target": "location", "top_k": 3})
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["roles"] == ["location"] and len(d["values"]) == 3 and d["reasoner"] == "cooccur"
    assert d["probabilities"] == sorted(d["probabilities"], reverse=True) and 0 < sum(d["probabilities"]) <= 1 + 1e-9
    joint = client.post("/ask", json={"known": "class=cup", "target": ["room", "location"], "top_k": 2}).json()
    assert joint["roles"] == ["room", "location"] and all(len(v) == 2 for v in joint["values"])
    hits = client.post("/search", json={"known": {"class": "cup"}, "top_k": 4}).json()["hits"]
    assert len(hits) == 4 and {"room", "location", "probability"} <= set(hits[0])
    about = client.get("/observations", params={"limit": 1}).json()["observations"][0]["iri"]
    w = client.post("/ask", json={"known": {"class": "cup"}, "target": "room", "write": True, "about": about,
                                  "top_k": 2}).json()
    assert len(w["predictions"]) == 2
    n = client.get("/sparql", params={"query": "SELECT (COUNT(?p) AS ?n) WHERE { GRAPH ?g { ?p a lk:Prediction } }"})
    assert int(n.json()["results"]["bindings"][0]["n"]["value"]) >= 2


def test_bad_bodies_are_422_naming_the_field(server):
    client, _ = server
    r = client.post("/observations", json={"observations": [{"object_id": 1}]})
    assert r.status_code == 422 and r.json()["field"] == "observations.0.properties"
    r = client.post("/ask", json={"known": {"class": "cup"}, "target": "location", "top_k": "many"})
    assert r.status_code == 422 and r.json()["field"] == "top_k"
    r = client.post("/ask", json={"known": {"class": "cup"}, "targett": "location"})
    assert r.status_code == 422 and r.json()["field"] == "targett"
    r = client.post("/ask", content=b"{not json", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "error" in r.json()
    r = client.post("/ask", json={"known": {"class": "cup", "material": "glas"}, "target": "location"})
    assert r.status_code == 422 and "glass" in r.json()["error"] and r.json()["field"] == "known"
    before = client.get("/observations").json()["total"]
    r = client.post("/observations", json={"observations": [{"properties": {"class": "cup"}},
                                                            {"properties": {"class": "cupp"}}]})
    assert r.status_code == 422 and "cup" in r.json()["error"]
    assert client.get("/observations").json()["total"] == before            # all or nothing
    r = client.post("/ask", json={"known": {"class": "cup"}, "target": "room", "reasoner": "link-arr"})
    assert r.status_code == 422 and "link-ar" in r.json()["error"]


def test_oversized_payload_is_413(server):
    client, _ = server
    big = {"observations": [{"properties": {"class": "cup"}, "source": "x" * 1000}] * 300}
    r = client.post("/observations", json=big)
    assert r.status_code == 413 and "limit" in r.json()["error"]

    def chunks():                                 # no Content-Length: counted while streaming
        for _ in range(50):
            yield b" " * 10_000
    r = client.post("/observations", content=chunks(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413


def test_sparql_protocol_read_only_and_no_update_without_allow_updates(server):
    client, _ = server
    q = "SELECT ?s WHERE { GRAPH ?g { ?s a lk:Observation } } LIMIT 2"
    for r in (client.get("/sparql", params={"query": q}),
              client.post("/sparql", data={"query": q}),
              client.post("/sparql", content=q, headers={"Content-Type": "application/sparql-query"})):
        assert r.status_code == 200 and r.headers["content-type"].startswith("application/sparql-results+json")
        assert len(r.json()["results"]["bindings"]) == 2
    assert client.get("/sparql", params={"query": "ASK { ?s ?p ?o }"}).json()["boolean"] is True
    c = client.get("/sparql", params={"query": "CONSTRUCT { ?s a lk:Observation } WHERE { GRAPH ?g { ?s a lk:Observation } } LIMIT 1"})
    assert c.headers["content-type"].startswith("application/n-triples") and c.text.count(" .\n") == 1
    bad = client.get("/sparql", params={"query": "SELEKT * WHERE { ?s ?p ?o }"})
    assert bad.status_code == 400 and "error" in bad.json()
    asked = client.get("/sparql", params={"query": "INSERT DATA { <urn:a> <urn:b> <urn:c> }"})
    assert asked.status_code == 400                                        # a query endpoint never updates
    upd = "INSERT DATA { GRAPH <urn:test:extra> { <urn:a> <urn:b> <urn:c> } }"
    r = httpx.post(str(client.base_url) + "/sparql", data={"update": upd})
    assert r.status_code == 401                                            # without the token
    r = client.post("/sparql", content=upd, headers={"Content-Type": "application/sparql-update"})
    assert r.status_code == 403 and "--allow-updates" in r.json()["error"]     # the token alone is not enough
    assert not client.get("/sparql", params={"query": "ASK { GRAPH <urn:test:extra> { ?s ?p ?o } }"}).json()["boolean"]


def test_train_and_reload(server):
    client, folder = server
    r = client.post("/train", json={"reasoner": "cooccur"})
    assert r.status_code == 200, r.text
    assert r.json()["saved"] and Path(r.json()["saved"]).exists()
    r = client.post("/reload", json={"reasoner": "cooccur"})
    assert r.status_code == 200 and r.json()["reasoner"] == "cooccur"
    assert client.post("/reload", json={"reasoner": "tucker"}).status_code == 404
    assert client.post("/train", json={"reasoner": "cooccur", "config": {"no_such_option": 1}}).status_code == 422


def test_concurrent_writers_and_readers_lose_or_tear_nothing(server):
    client, _ = server
    base = str(client.base_url)
    writers, readers, requests_each, per_request = 8, 8, 6, 5
    errors: list[str] = []
    done = threading.Event()

    def write(w: int) -> None:
        with httpx.Client(base_url=base, headers=AUTH, timeout=30) as c:
            for j in range(requests_each):
                obs = [{"properties": {"class": "cup", "material": "glass", "room": "kitchen"},
                        "object_id": f"w{w}-{j}-{k}"} for k in range(per_request)]
                r = c.post("/observations", json={"observations": obs})
                if r.status_code != 201:
                    errors.append(f"write {r.status_code}: {r.text}")

    def read(i: int) -> None:
        with httpx.Client(base_url=base, headers=AUTH, timeout=30) as c:
            while not done.is_set():
                r = c.post("/ask", json={"known": {"class": "cup"}, "target": "room"})
                if r.status_code != 200:
                    errors.append(f"ask {r.status_code}: {r.text}")
                r = c.get("/observations")
                if r.status_code != 200:
                    errors.append(f"list {r.status_code}")
                    continue
                for o in r.json()["observations"]:
                    if str(o["object_id"]).startswith("w") and len(o["properties"]) != 3:
                        errors.append(f"torn observation {o}")

    threads = [threading.Thread(target=read, args=(i,)) for i in range(readers)]
    threads += [threading.Thread(target=write, args=(w,)) for w in range(writers)]
    for t in threads:
        t.start()
    for t in threads[readers:]:
        t.join(timeout=120)
    done.set()
    for t in threads[:readers]:
        t.join(timeout=60)
    assert not errors, errors[:5]
    got = [o["object_id"] for o in client.get("/observations").json()["observations"]
           if str(o["object_id"]).startswith("w")]
    want = [f"w{w}-{j}-{k}" for w in range(writers) for j in range(requests_each) for k in range(per_request)]
    assert sorted(got) == sorted(want)                         # every observation exactly once


def test_non_loopback_bind_needs_a_token():
    r = subprocess.run([sys.executable, "-m", "linkkb.app.cli", "serve", "--host", "0.0.0.0", "--port", "1"],
                       capture_output=True, text=True, timeout=60,
                       env={k: v for k, v in os.environ.items() if k != "LINKKB_SERVE_TOKEN"})
    assert r.returncode == 2 and "needs a token" in r.stderr


@pytest.mark.filterwarnings("ignore:Using .httpx.")
def test_sparql_update_without_a_configured_token_is_refused():
    from fastapi.testclient import TestClient

    from linkkb.app.service import create_app

    kb = KnowledgeBase("link")
    kb.observe(make_observations())
    with TestClient(create_app(kb, reasoner="cooccur")) as c:
        r = c.post("/sparql", data={"update": "DROP ALL"})
        assert r.status_code == 403 and "--allow-updates" in r.json()["error"]
        assert len(kb) == 8
        assert c.post("/observations", json={"observations": [{"properties": {"class": "cup"}}]}).status_code == 201
        assert len(kb) == 9


def test_ask_with_an_english_command(server):
    client, _ = server
    r = client.post("/ask", json={"command": "where is the wet glass cup?", "top_k": 3})
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["roles"] == ["room", "location"] and d["parsed"]["known"]["class"] == ["cup"]
    r = client.post("/ask", json={"command": "where is the flurbish cup?"})
    assert r.status_code == 422 and r.json()["field"] == "command" and "flurbish" in r.json()["error"]
