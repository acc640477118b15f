"""SPARQL queries on a real ``linkkb serve`` run in a bounded pool: past the queue they get 503 with
Retry-After at once, a request's own ``timeout`` stops them, a large answer arrives whole or is cut
(never passed off truncated as complete), and graphs asked for as JSON come as JSON-LD."""

from __future__ import annotations

import json
import threading
import time

import httpx
import psutil
import pytest

from conftest import serve_kb

CARTESIAN = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l . ?m ?n2 ?o }"
STREAMING_CARTESIAN = "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }"


@pytest.fixture(scope="module")
def pool(tmp_path_factory):
    """A server with one SPARQL worker and room for one waiting query."""
    folder = tmp_path_factory.mktemp("pool") / "kb"
    with serve_kb(folder, "--reasoner", "cooccur", "--workers", "1", "--queue", "1", "--query-timeout", "30") as running:
        yield running


def test_a_requests_own_timeout_stops_its_query(pool):
    base, _ = pool
    t0 = time.monotonic()
    r = httpx.get(base + "/sparql", params={"query": CARTESIAN, "timeout": "1"}, timeout=60)
    assert r.status_code == 503 and "limit of 1 s" in r.json()["error"], r.text
    assert time.monotonic() - t0 < 20                           # not the server's 30 s


@pytest.mark.parametrize("value", ["0", "-1", "abc", "inf", "nan"])
def test_a_bad_timeout_is_400_naming_it(pool, value):
    base, _ = pool
    r = httpx.get(base + "/sparql", params={"query": "ASK {}", "timeout": value}, timeout=60)
    assert r.status_code == 400 and r.json()["field"] == "timeout", r.text


def test_past_the_queue_a_query_gets_503_with_retry_after_at_once(pool):
    base, proc = pool
    answers: list[tuple[int, float, dict]] = []

    def slow() -> None:
        t0 = time.monotonic()
        r = httpx.get(base + "/sparql", params={"query": CARTESIAN, "timeout": "3"}, timeout=60)
        answers.append((r.status_code, time.monotonic() - t0, dict(r.headers)))

    threads = [threading.Thread(target=slow) for _ in range(5)]
    for t in threads:
        t.start()
        time.sleep(0.1)
    for t in threads:
        t.join()
    assert [s for s, _, _ in answers] == [503] * 5
    refused = [(t, h) for s, t, h in answers if "retry-after" in h]
    assert len(refused) >= 3 and all(t < 2.5 for t, _ in refused)     # at most 2 admitted (1 running, 1 waiting)
    time.sleep(1.0)
    assert psutil.Process(proc.pid).children(recursive=True) == []     # the stopped query's worker is gone


def test_a_streaming_query_is_stopped_at_its_limit_and_the_pool_is_free_again(pool):
    base, _ = pool
    with httpx.Client(timeout=60) as c:
        try:
            with c.stream("GET", base + "/sparql", params={"query": STREAMING_CARTESIAN, "timeout": "1"}) as r:
                status = r.status_code
                body = b"".join(r.iter_raw())
            complete = True
        except httpx.RemoteProtocolError:                # cut after its first chunk: never "complete"
            complete = False
        if complete:
            assert status == 503, body[:200]
        r = c.get(base + "/sparql", params={"query": "ASK {}"})
        assert r.status_code == 200 and r.json()["boolean"] is True


def test_a_large_answer_arrives_whole(pool):
    base, _ = pool
    query = "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f }"                      # a few MB, streamed in chunks
    n = int(httpx.get(base + "/sparql", params={"query": "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"},
                      timeout=60).json()["results"]["bindings"][0]["n"]["value"])
    r = httpx.get(base + "/sparql", params={"query": query}, timeout=120)
    assert r.status_code == 200
    assert len(json.loads(r.content)["results"]["bindings"]) == n * n


def test_a_graph_asked_for_as_json_is_json_ld(pool):
    base, _ = pool
    r = httpx.get(base + "/sparql", params={"query": "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o } LIMIT 3"},
                  headers={"Accept": "application/json"}, timeout=60)
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/ld+json")
    assert isinstance(r.json(), list) and all("@id" in node for node in r.json())


def test_get_without_a_query_is_the_service_description(pool):
    import pyoxigraph as ox

    base, _ = pool
    r = httpx.get(base + "/sparql", timeout=60)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/turtle")
    g = ox.Store()
    g.load(r.content, format=ox.RdfFormat.TURTLE)
    sd = "http://www.w3.org/ns/sparql-service-description#"
    ask = lambda pattern: g.query(f"PREFIX sd: <{sd}> ASK {{ {pattern} }}")  # noqa: E731
    assert bool(ask(f"?s a sd:Service ; sd:endpoint <{base}/sparql> ; sd:supportedLanguage sd:SPARQL11Query ; "
                    "sd:feature sd:UnionDefaultGraph"))
    assert not bool(ask("?s sd:supportedLanguage sd:SPARQL11Update"))      # this server takes no update


@pytest.mark.parametrize("path", ["/health", "/sparql?query=ASK%20%7B%7D", "/sparql", "/openapi.json"])
def test_head_answers_every_get_path_without_a_body(pool, path):
    base, _ = pool
    got, head = httpx.get(base + path, timeout=60), httpx.head(base + path, timeout=60)
    assert head.status_code == got.status_code == 200 and head.content == b""
    assert head.headers["content-type"] == got.headers["content-type"]
    assert "HEAD" in httpx.options(base + path.split("?")[0], timeout=60).headers["allow"]
