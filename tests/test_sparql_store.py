"""The remote SPARQL store against a real ``oxigraph serve``: batched all-or-nothing writes, the
Graph Store Protocol and INSERT DATA paths, auth, stores that refuse or do not answer, KB folders."""

from __future__ import annotations

import base64
import http.server
import json
import threading

import httpx
import pytest

from linkkb import KnowledgeBase
from linkkb.app.cli import main
from linkkb.ontology import Observation, QueryError, write_jsonl
from linkkb.ontology import namespaces as ns
from linkkb.store.remote import STAGING_PREFIX, SparqlStore
from linkkb.store.base import StoreError, nt_iri, nt_literal
from servers import free_port

G = nt_iri(ns.OBSERVED_GRAPH)


@pytest.fixture
def base(sparql_server):
    httpx.post(sparql_server + "/update", data={"update": "DROP ALL"}, timeout=10).raise_for_status()
    return sparql_server


def blocks(n: int, start: int = 0) -> list[str]:
    """One block (two lines) per subject, like the KB's one block per observation node."""
    return [f"<urn:x:{i}> <urn:p> {nt_literal('v%d' % i)} {G} .\n<urn:x:{i}> <urn:q> <urn:y:{i}> {G} .\n"
            for i in range(start, start + n)]


def graphs(base: str) -> set[str]:
    r = httpx.post(base + "/query", data={"query": "SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } }"},
                   headers={"Accept": "application/sparql-results+json"}, timeout=10)
    return {b["g"]["value"] for b in r.json()["results"]["bindings"]}


def _requests(store: SparqlStore) -> list[tuple[str, str, str]]:
    """(method, URL path, content type) of every request the store sends from now on (httpx's hooks)."""
    sent: list[tuple[str, str, str]] = []
    store._client.event_hooks["request"] = [lambda r: sent.append((r.method, r.url.path,
                                                                   r.headers.get("content-type", "")))]
    return sent


def test_big_write_with_a_graph_store_url_is_one_streamed_nquads_post(base):
    store = SparqlStore(base + "/query", gsp=base + "/store", chunk_bytes=2000)
    sent = _requests(store)
    assert store.add_nquads(blocks(300)) == 300
    assert sent == [("POST", "/store", "application/n-quads")]
    assert store.count(ns.OBSERVED_GRAPH) == 600 and graphs(base) == {ns.OBSERVED_GRAPH}


def test_a_graph_store_url_that_refuses_nquads_gets_the_write_through_staging(base):
    proxy = auth_proxy(base, None, refuse_quads=True)         # a store whose GSP takes graphs only
    try:
        url = f"http://127.0.0.1:{proxy.server_address[1]}"
        store = SparqlStore(url + "/query", gsp=url + "/store", chunk_bytes=2000)
        sent = _requests(store)
        assert store.add_nquads(blocks(300)) == 300
        assert sent[0][2] == "application/n-quads" and len(sent) > 2
        assert store.count(ns.OBSERVED_GRAPH) == 600 and graphs(base) == {ns.OBSERVED_GRAPH}
        sent.clear()
        store.add_nquads(blocks(300, start=300))
        assert "application/n-quads" not in {c for _, _, c in sent}       # it does not ask again
        assert store.count(ns.OBSERVED_GRAPH) == 1200
    finally:
        proxy.shutdown()
        proxy.server_close()


@pytest.mark.parametrize("gsp", [True, False], ids=["graph-store-protocol", "insert-data"])
def test_big_write_is_chunked_through_staging(base, gsp):
    store = SparqlStore(base + "/query", gsp=base + "/store" if gsp else None, chunk_bytes=2000)
    store._quads_ok = False                     # the staging path, as for a GSP URL that refuses N-Quads
    sent = []
    real = store._send
    store._send = lambda *a, **k: sent.append(a[1]) or real(*a, **k)
    assert store.add_nquads(blocks(300)) == 300
    assert store.count(ns.OBSERVED_GRAPH) == 600
    writes = [u for u in sent if u.endswith("/store" if gsp else "/update")]
    assert 5 <= len(writes) <= 100                          # batches: not one request, not one per triple
    assert graphs(base) == {ns.OBSERVED_GRAPH}             # the staging graphs were moved and dropped
    got = {(s, p, o) for s, p, o in store.triples(ns.OBSERVED_GRAPH)}
    assert ("urn:x:7", "urn:p", "v7") in got and len(got) == 600


def test_small_write_is_one_insert_data(base):
    store = SparqlStore(base + "/query", gsp=base + "/store")
    sent = []
    real = store._send
    store._send = lambda *a, **k: sent.append(a[1]) or real(*a, **k)
    store.add_nquads(blocks(5))
    assert sent == [base + "/update"] and store.count() == 10


@pytest.mark.parametrize("gsp", [True, False], ids=["graph-store-protocol", "insert-data"])
def test_write_failing_midway_leaves_nothing(base, gsp):
    store = SparqlStore(base + "/query", gsp=base + "/store" if gsp else None, chunk_bytes=2000)
    store.add_nquads(blocks(3, start=1000))

    def failing():
        yield from blocks(200)
        raise RuntimeError("simulated crash after several chunks were written")

    with pytest.raises(RuntimeError, match="simulated crash"):
        store.add_nquads(failing())
    assert store.count() == 6 and graphs(base) == {ns.OBSERVED_GRAPH}


def test_rejected_update_is_a_clear_error_and_changes_nothing(base):
    store = SparqlStore(base + "/query")
    store.add_nquads(blocks(3))
    with pytest.raises(QueryError, match=r"rejected the update \(HTTP 400\)"):
        store.update("INSERT DATA { GRAPH <urn:g> { <urn:a> <urn:b> } }")
    with pytest.raises(QueryError, match=f"{base}/query rejected the query"):
        store.query("SELEKT ?s WHERE { ?s ?p ?o }")
    assert store.count() == 6


def test_store_that_does_not_answer_names_the_url_after_a_bounded_retry():
    url = f"http://127.0.0.1:{free_port()}/query"
    store = SparqlStore(url, retries=3, timeout=2)
    with pytest.raises(StoreError, match=rf"the SPARQL store at {url} does not answer \(3 tries\)"):
        store.query("ASK {}")                           # exactly the 3 tries it was given, then the error
    kb_error = None
    try:
        KnowledgeBase("link", store=SparqlStore(url, retries=2, timeout=2)).observe({"class": "cup"})
    except StoreError as e:
        kb_error = str(e)
    assert kb_error and url.replace("/query", "/update") in kb_error


def test_missing_endpoint_and_bad_url(monkeypatch):
    monkeypatch.delenv("LINKKB_SPARQL_ENDPOINT", raising=False)
    with pytest.raises(StoreError, match="needs an endpoint URL"):
        KnowledgeBase("link", store="sparql")
    with pytest.raises(StoreError, match="must start with http"):
        SparqlStore("localhost:7878/query")


# ---- auth: a real reverse proxy in front of the server that demands credentials ----------------------
class _AuthProxy(http.server.ThreadingHTTPServer):
    daemon_threads = True


def auth_proxy(upstream: str, expected: "str | None", refuse_quads: bool = False):
    """A real proxy to ``upstream`` that demands ``expected`` as the Authorization header (None:
    any), and with ``refuse_quads`` answers 415 to N-Quads bodies, as a graph-only GSP does."""
    class Handler(http.server.BaseHTTPRequestHandler):
        def log_message(self, *a):
            pass

        def _forward(self):
            if refuse_quads and self.headers.get("Content-Type") == "application/n-quads":
                _read_chunked(self.rfile) if self.headers.get("Transfer-Encoding") else None
                self.send_response(415)
                self.send_header("Content-Length", "0")
                self.end_headers()
                return
            if expected is not None and self.headers.get("Authorization") != expected:
                self.send_response(401)
                self.send_header("Content-Length", "12")
                self.end_headers()
                self.wfile.write(b"unauthorized")
                return
            if self.headers.get("Transfer-Encoding", "").lower() == "chunked":
                body = _read_chunked(self.rfile)
            else:
                body = self.rfile.read(int(self.headers.get("Content-Length") or 0))
            keep = {k: v for k, v in self.headers.items() if k.lower() in ("content-type", "accept")}
            r = httpx.request(self.command, upstream + self.path, content=body, headers=keep, timeout=10)
            self.send_response(r.status_code)
            for k in ("content-type",):
                if k in r.headers:
                    self.send_header(k, r.headers[k])
            self.send_header("Content-Length", str(len(r.content)))
            self.end_headers()
            self.wfile.write(r.content)

        do_GET = do_POST = do_PUT = do_DELETE = _forward

    server = _AuthProxy(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def _read_chunked(rfile) -> bytes:
    """An HTTP/1.1 chunked request body (what a streamed upload sends)."""
    out = b""
    while True:
        size = int(rfile.readline().split(b";")[0].strip(), 16)
        if size == 0:
            while rfile.readline() not in (b"\r\n", b"\n", b""):
                pass
            return out
        out += rfile.read(size)
        rfile.readline()


@pytest.mark.parametrize("kind", ["basic", "bearer"])
def test_basic_and_bearer_auth(base, kind):
    expected = ("Basic " + base64.b64encode(b"robot:s3cret").decode()) if kind == "basic" else "Bearer tok-1"
    proxy = auth_proxy(base, expected)
    try:
        url = f"http://127.0.0.1:{proxy.server_address[1]}"
        creds = {"auth": ("robot", "s3cret")} if kind == "basic" else {"token": "tok-1"}
        store = SparqlStore(url + "/query", gsp=url + "/store", chunk_bytes=500, **creds)
        store.add_nquads(blocks(20))
        assert store.count() == 40
        with pytest.raises(StoreError, match="refused the credentials"):
            SparqlStore(url + "/query", gsp=url + "/store", chunk_bytes=500, token="wrong").add_nquads(blocks(20))
        with pytest.raises(StoreError, match="refused the credentials"):
            SparqlStore(url + "/query", token="wrong").query("ASK {}")
    finally:
        proxy.shutdown()
        proxy.server_close()


def test_kb_folder_on_a_remote_store_records_urls_not_credentials(base, tmp_path, observations, monkeypatch):
    monkeypatch.setenv("LINKKB_SPARQL_TOKEN", "not-in-the-folder")
    kb = KnowledgeBase("link", store="sparql", endpoint=base + "/query", path=tmp_path / "kb")
    kb.observe(observations)
    kb.close()
    meta = (tmp_path / "kb" / "kb.json").read_text()
    assert "not-in-the-folder" not in meta and not (tmp_path / "kb" / "oxigraph").exists()
    assert json.loads(meta)["store_options"]["endpoint"] == base + "/query"
    again = KnowledgeBase(path=tmp_path / "kb")
    assert again.store.kind == "sparql" and len(again) == len(observations)
    assert sorted(sorted(o.pairs) for o in again.observations()) == sorted(sorted(o.pairs) for o in observations)


def test_cli_store_sparql_endpoint(base, tmp_path, capsys, observations):
    write_jsonl(tmp_path / "a.jsonl", observations)
    assert main(["import", str(tmp_path / "a.jsonl"), "--store", "sparql", "--endpoint", base + "/query",
                 "--gsp-endpoint", base + "/store"]) == 0
    capsys.readouterr()
    assert main(["stats", "--store", "sparql", "--endpoint", base + "/query"]) == 0
    counts = dict(line.rsplit(None, 1) for line in capsys.readouterr().out.splitlines()[2:8])
    assert counts["observations"] == str(len(observations))
    bad = [Observation.make({"class": "cup"}, object_id=i) for i in range(30)]
    bad.append(Observation.make({"class": "cup", "material": "glas"}, object_id="x"))
    write_jsonl(tmp_path / "bad.jsonl", bad)
    assert main(["import", str(tmp_path / "bad.jsonl"), "--store", "sparql", "--endpoint", base + "/query"]) == 2
    assert "glass" in capsys.readouterr().err
    assert not any(g.startswith(STAGING_PREFIX) for g in graphs(base))
    with KnowledgeBase(store=SparqlStore(base + "/query")) as kb:
        assert len(kb) == len(observations)
