"""The HTTP side of ``/sparql`` and of every route, on a real ``linkkb serve``: content negotiation
(406 naming the types), strict request reading, updates only with ``--allow-updates`` and checked by
the KB, OPTIONS and Allow on every route, and CORS off unless ``--cors ORIGIN``."""

from __future__ import annotations

import subprocess
import sys

import httpx
import pytest

from linkkb import KnowledgeBase
from linkkb.ontology import namespaces as ns
from conftest import make_observations
from w3c_protocol import TOKEN, linkkb_endpoint

APP = "https://app.example"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """(base URL of a server with a token, --allow-updates and --cors APP, base URL of a plain one)."""
    folder = tmp_path_factory.mktemp("http")
    for name in ("open", "plain"):
        with KnowledgeBase("link", path=folder / name) as kb:
            kb.observe(make_observations())
    import contextlib

    with contextlib.ExitStack() as stack:
        updates = stack.enter_context(linkkb_endpoint(folder / "open", cors=(APP,)))
        plain = stack.enter_context(linkkb_endpoint(folder / "plain", updates=False))
        yield updates.query_url[:-len("/sparql")], plain.query_url[:-len("/sparql")]


def test_accept_picks_the_format_and_406_lists_them(served):
    base, _ = served
    q = {"query": "SELECT ?s WHERE { ?s a lk:Observation } LIMIT 1"}
    for accept, ctype in (("text/csv", "text/csv"), ("application/sparql-results+xml;q=0.9, text/tab-separated-values",
                          "text/tab-separated-values"), ("*/*", "application/sparql-results+json"),
                          ("text/*", "text/csv")):
        r = httpx.get(base + "/sparql", params=q, headers={**AUTH, "Accept": accept})
        assert r.status_code == 200 and r.headers["content-type"].startswith(ctype), accept
    r = httpx.get(base + "/sparql", params=q, headers={**AUTH, "Accept": "text/turtle"})
    assert r.status_code == 406 and "application/sparql-results+json" in r.json()["error"]
    g = {"query": "CONSTRUCT { ?s a lk:Observation } WHERE { ?s a lk:Observation }"}
    r = httpx.get(base + "/sparql", params=g, headers={**AUTH, "Accept": "application/ld+json"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("application/ld+json") and len(r.json()) == 8
    r = httpx.get(base + "/sparql", params=g, headers={**AUTH, "Accept": "text/csv"})
    assert r.status_code == 406 and "text/turtle" in r.json()["error"]


def test_requests_are_read_strictly(served):
    base, _ = served
    s = base + "/sparql"
    r = httpx.post(s, content="ASK {}".encode("utf-16"), headers={**AUTH, "Content-Type": "application/sparql-query"})
    assert r.status_code == 400 and "not UTF-8" in r.json()["error"]
    r = httpx.post(s, content=b"update=CLEAR%20ALL&update=CLEAR%20ALL", headers={**AUTH, "Content-Type":
                                                                                 "application/x-www-form-urlencoded"})
    assert r.status_code == 400 and "2 update values" in r.json()["error"]
    r = httpx.head(s, params={"update": "CLEAR ALL"}, headers=AUTH)
    assert r.status_code in (400, 405)                                     # an update only by POST
    r = httpx.post(s, content="query=ASK%20%7B%20FILTER(%22%C3%A9%22%20%3D%20%22é%22)%20%7D".encode(),
                   headers={**AUTH, "Content-Type": "application/x-www-form-urlencoded"})
    assert r.json()["boolean"] is True                                     # raw UTF-8 in a form body is fine
    r = httpx.post(s, content=b"query=ASK%20%7B%7D\xff", headers={**AUTH, "Content-Type":
                                                                  "application/x-www-form-urlencoded"})
    assert r.status_code == 400 and "not UTF-8" in r.json()["error"]
    r = httpx.get(s, params={"query": "ASK {}", "using-graph-uri": "urn:g"}, headers=AUTH)
    assert r.status_code == 400 and r.json()["field"] == "using-graph-uri"
    r = httpx.get(s, params={"query": "ASK {}", "default-graph-uri": "not an iri"}, headers=AUTH)
    assert r.status_code == 400 and "not an absolute IRI" in r.json()["error"]
    r = httpx.get(s, params={"query": "ASK { ?s ?p ?o }", "default-graph-uri": "urn:none"}, headers=AUTH)
    assert r.json()["boolean"] is False                                    # the dataset is used, not ignored


def test_updates_go_through_the_kb(served):
    base, plain = served
    s = base + "/sparql"
    cup = {"query": f"SELECT ?s WHERE {{ ?s lk:class <{ns.VAL}class/cup> }} LIMIT 1"}
    first = httpx.get(s, params=cup, headers=AUTH).json()["results"]["bindings"][0]["s"]["value"]
    bad = f"INSERT DATA {{ GRAPH <{ns.OBSERVED_GRAPH}> {{ <{first}> lk:class <{ns.VAL}class/bowl> }} }}"
    r = httpx.post(s, data={"update": bad}, headers=AUTH)
    assert r.status_code == 400 and "single-valued" in r.json()["error"]
    ask = {"query": f"ASK {{ <{first}> lk:class <{ns.VAL}class/bowl> }}"}
    assert httpx.get(s, params=ask, headers=AUTH).json()["boolean"] is False
    r = httpx.post(s, data={"update": "LOAD <http://127.0.0.1:9/x.ttl>"}, headers=AUTH)
    assert r.status_code == 400 and "network" in r.json()["error"]
    r = httpx.post(s, data={"update": "INSERT DATA { GRAPH <urn:t> { <s> <p> <o> } }"}, headers=AUTH)
    assert r.status_code == 204                                             # relative IRIs: the endpoint is the base
    resolved = {"query": f"ASK {{ GRAPH <urn:t> {{ <{base}/s> <{base}/p> <{base}/o> }} }}"}
    assert httpx.get(s, params=resolved, headers=AUTH).json()["boolean"] is True
    assert httpx.post(plain + "/sparql", data={"update": "CLEAR ALL"}).status_code == 403


def test_allow_updates_needs_a_token(tmp_path):
    r = subprocess.run([sys.executable, "-m", "linkkb.app.cli", "serve", "--port", "1", "--allow-updates"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "--allow-updates needs a token" in r.stderr


@pytest.mark.parametrize("path, allow", [("/sparql", "GET, HEAD, POST, OPTIONS"),
                                         ("/observations", "GET, HEAD, POST, OPTIONS"),
                                         ("/ask", "POST, OPTIONS"), ("/health", "GET, HEAD, OPTIONS")])
def test_options_and_allow_on_every_route(served, path, allow):
    base, plain = served
    for server in (base, plain):
        r = httpx.options(server + path)                                   # no token needed to ask
        assert r.status_code == 204 and r.headers["allow"] == allow
    r = httpx.put(base + path, headers=AUTH)
    assert r.status_code == 405 and r.headers["allow"] == allow
    assert httpx.options(base + "/nowhere").status_code == 404


def test_cors_is_off_by_default_and_on_for_the_named_origins(served):
    base, plain = served
    pre = {"Origin": APP, "Access-Control-Request-Method": "POST", "Access-Control-Request-Headers": "content-type"}
    r = httpx.options(plain + "/sparql", headers=pre)
    assert not [h for h in r.headers if h.lower().startswith("access-control")]
    r = httpx.get(plain + "/health", headers={"Origin": APP})
    assert "access-control-allow-origin" not in r.headers
    r = httpx.options(base + "/sparql", headers=pre)
    assert r.headers["access-control-allow-origin"] == APP and "POST" in r.headers["access-control-allow-methods"]
    r = httpx.get(base + "/sparql", params={"query": "ASK {}"}, headers={**AUTH, "Origin": APP})
    assert r.headers["access-control-allow-origin"] == APP
    r = httpx.get(base + "/sparql", params={"query": "ASK {}"}, headers={**AUTH, "Origin": "https://evil.example"})
    assert "access-control-allow-origin" not in r.headers


@pytest.mark.parametrize("update", ["DROP ALL", "CLEAR ALL", "drop silent all", "CLEAR SILENT ALL"])
def test_drop_all_and_clear_all_need_their_own_flag(served, update):
    base, _ = served
    count = "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"
    before = httpx.get(base + "/sparql", params={"query": count}, headers=AUTH).json()
    r = httpx.post(base + "/sparql", data={"update": update}, headers=AUTH)
    assert r.status_code == 403 and "--allow-drop-all" in r.json()["error"], r.text
    assert httpx.get(base + "/sparql", params={"query": count}, headers=AUTH).json() == before
