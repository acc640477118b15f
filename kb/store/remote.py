"""A remote SPARQL 1.1 store: the KB's facts in any triplestore that speaks the SPARQL 1.1 protocols.

Three URLs, as the W3C protocols define them (https://www.w3.org/TR/sparql11-protocol/ and
https://www.w3.org/TR/sparql11-http-rdf-update/):

- ``query``: SPARQL 1.1 Query (POST, form-encoded). SELECT/ASK answers are read as
  ``application/sparql-results+json``, CONSTRUCT/DESCRIBE answers as N-Triples.
- ``update``: SPARQL 1.1 Update (POST, form-encoded). Defaults to the query URL with a trailing
  ``/query`` replaced by ``/update`` (Oxigraph, Fuseki), else to the query URL itself (Virtuoso, QLever).
- ``gsp`` (optional): the Graph Store Protocol URL. A bulk write is then one streamed POST of
  N-Quads to it (one request, so one transaction in the store), and
  graph reads GET ``gsp?graph=IRI``; without it (or if the URL refuses N-Quads), writes are chunked
  through staging graphs and reads are streamed ``CONSTRUCT`` queries.

Credentials: ``auth=("user", "password")`` (HTTP basic; any ``httpx.Auth`` also works) or
``token="..."`` (``Authorization: Bearer``), else the environment variables ``LINKKB_SPARQL_USER`` /
``LINKKB_SPARQL_PASSWORD`` (``LINKKB_SPARQL_AUTH=digest`` for digest) or ``LINKKB_SPARQL_TOKEN``. They are never written to the KB folder. ``LINKKB_SPARQL_ENDPOINT``,
``LINKKB_SPARQL_UPDATE`` and ``LINKKB_SPARQL_GSP`` supply the URLs when none are given.

All or nothing. A write that fits in one request (``chunk_bytes``, default 4 MB) is one ``INSERT
DATA`` update, atomic by itself. With a GSP URL, a bigger one is one streamed N-Quads POST, which the
store loads in one transaction (an aborted body changes nothing). Without one, a bigger write goes
in chunks to fresh *staging graphs*
(``urn:linkkb:staging:<uuid>:<n>``, one per target graph), then moved into place by a single update
request (``ADD SILENT <staging> TO <target> ; DROP SILENT GRAPH <staging>``), which the store runs as one
transaction. If anything fails before that last request (a bad row, a rejected chunk, a store that
stops answering, Ctrl-C), the staging graphs are dropped and the target graphs were never touched.
Staging rather than "delete what was written" because a delete cannot tell our half-written triples
from identical triples that were already there.

The store's default graph must be the union of its named graphs for SPARQL typed by users
(``oxigraph serve --union-default-graph``, Fuseki ``tdb2:unionDefaultGraph true``; GraphDB, Virtuoso
and QLever do this already); the KB's own queries name their graphs. See ``docs/stores.md``.
"""

from __future__ import annotations

import io
import itertools
import os
import tempfile
import time
import uuid
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from linkkb.ontology import DataFormatError, QueryError

from linkkb.store.base import FORMATS, Capabilities, SelectResult, Store, StoreError, oxigraph_value, terms_of_answer, with_prefixes

STAGING_PREFIX = "urn:linkkb:staging:"
RESULTS_JSON = "application/sparql-results+json"
N_TRIPLES = "application/n-triples"
N_QUADS = "application/n-quads"


class SparqlStore(Store):
    """The KB's store on a remote SPARQL 1.1 endpoint (see the module docstring)."""

    kind = "sparql"
    capabilities = Capabilities(snapshot_reads=True)     # the server isolates its own requests

    def __init__(self, endpoint: str | None = None, update: str | None = None, gsp: str | None = None,
                 auth: tuple[str, str] | None = None, token: str | None = None, timeout: float = 30.0,
                 retries: int = 3, chunk_bytes: int = 4 << 20) -> None:
        try:
            import httpx
        except ImportError:
            raise StoreError("the 'sparql' store needs httpx: pip install 'linkkb[sparql]'") from None
        self._httpx = httpx
        endpoint = endpoint or os.environ.get("LINKKB_SPARQL_ENDPOINT")
        if not endpoint:
            raise StoreError("the 'sparql' store needs an endpoint URL (endpoint=..., --endpoint URL "
                             "or LINKKB_SPARQL_ENDPOINT), e.g. http://127.0.0.1:7878/query")
        for name, url in (("endpoint", endpoint), ("update", update), ("gsp", gsp)):
            if url is not None and not url.startswith(("http://", "https://")):
                raise StoreError(f"the SPARQL {name} URL {url!r} must start with http:// or https://")
        self.query_url = endpoint
        self.update_url = (update or os.environ.get("LINKKB_SPARQL_UPDATE")
                           or (endpoint[:-len("/query")] + "/update" if endpoint.endswith("/query") else endpoint))
        self.gsp_url = gsp or os.environ.get("LINKKB_SPARQL_GSP") or None
        if auth is None and os.environ.get("LINKKB_SPARQL_USER"):
            auth = (os.environ["LINKKB_SPARQL_USER"], os.environ.get("LINKKB_SPARQL_PASSWORD", ""))
        if isinstance(auth, tuple) and os.environ.get("LINKKB_SPARQL_AUTH", "basic").lower() == "digest":
            auth = httpx.DigestAuth(*auth)        # Virtuoso's /sparql-auth (untested here: no Virtuoso)
        token = token or os.environ.get("LINKKB_SPARQL_TOKEN")
        headers = {"User-Agent": "linkkb"}
        if token:
            headers["Authorization"] = f"Bearer {token}"
        self.retries, self.chunk_bytes = max(1, retries), chunk_bytes
        self._quads_ok = True                 # the GSP URL takes N-Quads POSTs (until it refuses one)
        self._client = httpx.Client(auth=auth, headers=headers, timeout=timeout)

    def options(self) -> dict:
        """The URLs (never the credentials): what ``kb.json`` records to reopen the KB."""
        return {"endpoint": self.query_url, "update": self.update_url, "gsp": self.gsp_url}

    def __repr__(self) -> str:
        return f"SparqlStore({self.query_url!r})"

    # ---- HTTP with a bounded retry -----------------------------------------------------------------
    def _send(self, method: str, url: str, what: str, stream: bool = False, allow: tuple = (), **kw):
        """One request; connection failures and 5xx answers are retried ``retries`` times with a
        growing pause, then reported naming the URL. A 4xx answer is the store refusing the request:
        reported at once with the store's own message."""
        httpx = self._httpx
        last = ""
        for attempt in range(self.retries):
            if attempt:
                time.sleep(0.2 * 2 ** (attempt - 1))
            try:
                req = self._client.build_request(method, url, **kw)
                r = self._client.send(req, stream=stream)
            except httpx.TransportError as e:
                last = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
                continue
            if r.status_code in allow:
                return r
            if r.status_code >= 500:
                last = f"HTTP {r.status_code}: {_body(r)}"
                r.close()
                continue
            if r.status_code in (401, 403):
                text = _body(r)
                r.close()
                raise StoreError(f"the SPARQL store at {url} refused the credentials (HTTP {r.status_code}): "
                                 f"{text}; set auth/token or LINKKB_SPARQL_USER/PASSWORD/TOKEN")
            if r.status_code >= 400:
                text = _body(r)
                r.close()
                cls = QueryError if r.status_code == 400 else StoreError
                raise cls(f"the SPARQL store at {url} rejected the {what} (HTTP {r.status_code}): {text}")
            return r
        raise StoreError(f"the SPARQL store at {url} does not answer ({self.retries} tries): {last}")

    def _update(self, text: str) -> None:
        self._send("POST", self.update_url, "update", data={"update": text}).close()

    # ---- writing ----------------------------------------------------------------------------------
    def add_nquads(self, lines: Iterable[str], check=None) -> int:
        """Write N-Quads blocks all or nothing: a write that fits in ``chunk_bytes`` is one INSERT
        DATA; a bigger one is one streamed Graph Store Protocol POST of N-Quads when there is a GSP
        URL (:meth:`_post_nquads`), else staging graphs then one move. ``check`` (if given)
        is called before each request or streamed chunk; an exception from it aborts the write."""
        if self.gsp_url and self._quads_ok:
            head, rest, size = [], iter(lines), 0
            for block in rest:
                head.append(block)
                size += len(block)
                if size >= self.chunk_bytes:
                    return self._post_nquads(head, rest, check)
            lines = head
        return self._add_staged(lines, check)

    def _add_staged(self, lines: Iterable[str], check=None) -> int:
        """One INSERT DATA, or chunks into staging graphs then one move (the module docstring)."""
        run = uuid.uuid4().hex[:16]
        staging: dict[str, str] = {}          # target graph -> its staging graph
        chunk: dict[str, list[str]] = {}      # target graph -> N-Triples lines of the pending chunk
        size = count = 0
        try:
            for block in lines:
                count += 1
                for line in block.splitlines():
                    body, graph = _split_graph(line)
                    chunk.setdefault(graph, []).append(body)
                    size += len(body) + 3
                if size >= self.chunk_bytes:
                    if check is not None:
                        check()
                    self._write_chunk(chunk, staging, run)
                    chunk, size = {}, 0
            if check is not None:
                check()
            if not staging:                   # the whole write is one request: atomic as it is
                if chunk:
                    self._update(_insert_data(chunk))
                return count
            if chunk:
                self._write_chunk(chunk, staging, run)
            # SILENT: a retry of a move the store already made (its answer lost) must not fail
            moves = " ;\n".join(f"ADD SILENT <{s}> TO <{g}> ; DROP SILENT GRAPH <{s}>" for g, s in staging.items())
            self._update(moves)
            staging = {}
            return count
        finally:
            if staging:                       # failed before the move: the targets were never touched
                self._drop_staging(staging)

    def _post_nquads(self, head: list[str], rest: Iterator[str], check=None) -> int:
        """One streamed POST of N-Quads to the GSP URL: the body is made while it is sent, and a copy
        goes to a local spool file. The store loads one request in one transaction, so an aborted
        body (``check`` raising, Ctrl-C, a bad line) leaves it unchanged. A connection failure or
        5xx answer is retried from the spool; a URL that refuses N-Quads (400, 405, 415) gets the
        same lines through staging graphs, and later writes go there at once."""
        with tempfile.TemporaryFile() as spool:
            body = _SpooledBody(itertools.chain(head, rest), spool, check)
            answer = self._try_post(body)
            if answer is None or answer.startswith("HTTP 5"):
                answer = self._retry_post(body, spool, answer or "")
            if answer == "":
                return body.count
            if answer.split()[1].rstrip(":") not in ("400", "405", "415"):
                raise StoreError(f"the SPARQL store at {self.gsp_url} rejected the graph store write ({answer})")
            self._quads_ok = False
            body.finish()
            spool.seek(0)
            self._add_staged(_spooled_lines(spool), check)
            return body.count

    def _try_post(self, content) -> "str | None":
        """POST ``content`` (bytes or an iterator of them) as N-Quads: "" when stored, "HTTP <code>:
        <body>" when the store answered otherwise, None when the connection failed."""
        try:
            r = self._client.post(self.gsp_url, content=content, headers={"Content-Type": N_QUADS})
        except self._httpx.TransportError:
            return None
        if r.status_code < 300:
            return ""
        if r.status_code in (401, 403):
            raise StoreError(f"the SPARQL store at {self.gsp_url} refused the credentials (HTTP {r.status_code}): "
                             f"{_body(r)}; set auth/token or LINKKB_SPARQL_USER/PASSWORD/TOKEN")
        return f"HTTP {r.status_code}: {_body(r)}"

    def _retry_post(self, body: "_SpooledBody", spool, last: str) -> str:
        body.finish()
        for attempt in range(1, self.retries):
            time.sleep(0.2 * 2 ** (attempt - 1))
            spool.seek(0)
            answer = self._try_post(iter(lambda: spool.read(1 << 20), b""))
            if answer is not None and not answer.startswith("HTTP 5"):
                return answer
            last = answer or last
        raise StoreError(f"the SPARQL store at {self.gsp_url} does not answer ({self.retries} tries): "
                         f"{last or 'the connection failed'}")

    def _write_chunk(self, chunk: dict[str, list[str]], staging: dict[str, str], run: str) -> None:
        for graph in chunk:
            if graph not in staging:
                staging[graph] = f"{STAGING_PREFIX}{run}:{len(staging)}"
        if self.gsp_url:
            for graph, body in chunk.items():
                self._send("POST", self.gsp_url, "graph store write", params={"graph": staging[graph]},
                           content="".join(b + " .\n" for b in body).encode(),
                           headers={"Content-Type": N_TRIPLES}).close()
        else:
            self._update(_insert_data({staging[g]: body for g, body in chunk.items()}))

    def _drop_staging(self, staging: dict[str, str]) -> None:
        try:
            self._update(" ;\n".join(f"DROP SILENT GRAPH <{s}>" for s in staging.values()))
        except Exception as e:  # noqa: BLE001 - the original error matters more; say what is left
            import warnings

            warnings.warn(f"could not drop the staging graphs {', '.join(staging.values())} on the SPARQL "
                          f"store at {self.update_url} ({e}); they hold no observed facts of the KB but "
                          "can be removed with DROP GRAPH")

    def update(self, sparql_update: str, base_iri: str | None = None) -> None:
        self._update(with_prefixes(_with_base(sparql_update, base_iri)))

    def staged_copy(self) -> Store:
        raise StoreError(f"the SPARQL store at {self.query_url} cannot be copied to try an update first; "
                         "run updates on that store directly")

    # ---- reading ----------------------------------------------------------------------------------
    def query_terms(self, sparql: str, functions: "dict | None" = None, default_graph: Sequence[str] | None = None,
                    named_graphs: Sequence[str] | None = None, base_iri: str | None = None):
        """The store's answer parsed by pyoxigraph (SPARQL JSON results or N-Triples); the protocol
        dataset travels as ``default-graph-uri`` / ``named-graph-uri``."""
        import pyoxigraph as ox

        data: dict[str, object] = {"query": with_prefixes(_with_base(sparql, base_iri))}
        if default_graph is not None or named_graphs is not None:
            data.update({"default-graph-uri": list(default_graph or ()), "named-graph-uri": list(named_graphs or ())})
        r = self._send("POST", self.query_url, "query", data=data,
                       headers={"Accept": f"{RESULTS_JSON}, {N_TRIPLES};q=0.9"})
        ctype = r.headers.get("content-type", "").split(";")[0].strip()
        if ctype in (RESULTS_JSON, "application/json"):
            try:
                return terms_of_answer(ox.parse_query_results(r.content, format=ox.QueryResultsFormat.JSON))
            except SyntaxError as e:
                raise StoreError(f"the SPARQL store at {self.query_url} sent invalid SPARQL JSON: {e}") from None
        return list(ox.parse(r.content, format=ox.RdfFormat.N_TRIPLES))

    def query(self, sparql: str, functions: "dict | None" = None):
        answer = self.query_terms(sparql)
        if isinstance(answer, SelectResult):
            return SelectResult(answer.variables, ({n: None if row.get(n) is None else oxigraph_value(row[n])
                                                    for n in answer.variables} for row in answer))
        if isinstance(answer, bool):
            return answer
        return [(oxigraph_value(t.subject), oxigraph_value(t.predicate), oxigraph_value(t.object)) for t in answer]

    def _parse(self, stream) -> Iterator[tuple]:
        import pyoxigraph as ox

        for t in ox.parse(stream, format=ox.RdfFormat.N_TRIPLES):
            yield oxigraph_value(t.subject), oxigraph_value(t.predicate), oxigraph_value(t.object), None

    def triples(self, graph: str) -> Iterator[tuple[str, str, object]]:
        """Every triple of a named graph, streamed (GSP GET, else a CONSTRUCT query)."""
        if self.gsp_url:
            r = self._send("GET", self.gsp_url, "graph read", stream=True, allow=(404,), params={"graph": graph},
                           headers={"Accept": N_TRIPLES})
            if r.status_code == 404:              # GSP: a graph that does not exist
                r.close()
                return
        else:
            r = self._send("POST", self.query_url, "query", stream=True,
                           data={"query": f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{graph}> {{ ?s ?p ?o }} }}"},
                           headers={"Accept": N_TRIPLES})
        try:
            for s, p, o, _ in self._parse(_ResponseReader(r)):
                yield str(s), str(p), o
        finally:
            r.close()

    def count(self, graph: str | None = None) -> int:
        where = f"GRAPH <{graph}> {{ ?s ?p ?o }}" if graph else "GRAPH ?g { ?s ?p ?o }"
        rows = self.query(f"SELECT (COUNT(*) AS ?n) WHERE {{ {where} }}")
        return int(rows[0]["n"])

    def dump(self, path: str | Path, fmt: str, graphs: Sequence[str]) -> None:
        """Read the graphs into a local Oxigraph store and write them from there."""
        if fmt not in FORMATS:
            raise DataFormatError(f"unknown RDF export format {fmt!r}; use one of {', '.join(FORMATS)}")
        import pyoxigraph as ox

        from linkkb.store.base import OxigraphStore

        local = OxigraphStore()
        for g in graphs:
            graph = ox.NamedNode(g)
            local.add_quads(ox.Quad(t.subject, t.predicate, t.object, graph) for t in self._graph_terms(g))
        local.dump(path, fmt, graphs)

    def _graph_terms(self, graph: str) -> Iterator:
        """The triples of a named graph as pyoxigraph terms, parsed as they stream in."""
        import pyoxigraph as ox

        r = self._send("POST", self.query_url, "query", stream=True,
                       data={"query": f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{graph}> {{ ?s ?p ?o }} }}"},
                       headers={"Accept": N_TRIPLES})
        try:
            yield from ox.parse(_ResponseReader(r), format=ox.RdfFormat.N_TRIPLES)
        finally:
            r.close()

    def close(self) -> None:
        client = getattr(self, "_client", None)
        if client is not None:
            client.close()
            self._client = None

    def __del__(self) -> None:           # a KB dropped without close() must not leak its connections
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


# ---- helpers ---------------------------------------------------------------------------------------
def _body(r) -> str:
    try:
        text = r.read().decode("utf-8", "replace")
    except Exception:  # noqa: BLE001 - a broken body is reported as such
        return "(no readable body)"
    text = " ".join(text.split())
    return text[:500] + ("..." if len(text) > 500 else "") if text else "(empty body)"


class _SpooledBody:
    """The bytes of N-Quads blocks in pieces of about 1 MB, each also written to ``spool``;
    ``check`` runs before each piece, and :meth:`finish` spools what was not sent yet."""

    def __init__(self, blocks: Iterator[str], spool, check=None) -> None:
        self._blocks, self._spool, self._check = blocks, spool, check
        self.count = 0

    def __iter__(self) -> Iterator[bytes]:
        piece: list[str] = []
        size = 0
        for block in self._blocks:
            self.count += 1
            piece.append(block)
            size += len(block)
            if size >= 1 << 20:
                yield self._spooled(piece)
                piece, size = [], 0
        data = self._spooled(piece)
        if data:                        # an empty piece would end a chunked body early
            yield data

    def _spooled(self, piece: list[str]) -> bytes:
        if self._check is not None:
            self._check()
        data = "".join(piece).encode()
        self._spool.write(data)
        return data

    def finish(self) -> None:
        for _ in self:
            pass


def _spooled_lines(spool) -> Iterator[str]:
    for line in spool:
        yield line.decode()


def _split_graph(line: str) -> tuple[str, str]:
    """(N-Triples body without the final dot, graph IRI) of an N-Quads line written by the KB."""
    body = line.rstrip()
    if not body.endswith(" .") or not body[:-2].endswith(">"):
        raise DataFormatError(f"not an N-Quads line in a named graph: {line!r}")
    body = body[:-2]
    cut = body.rfind(" <")
    if cut < 0:
        raise DataFormatError(f"not an N-Quads line in a named graph: {line!r}")
    return body[:cut], body[cut + 2:-1]


def _insert_data(chunk: dict[str, list[str]]) -> str:
    parts = [f"GRAPH <{g}> {{\n" + " .\n".join(body) + " .\n}" for g, body in chunk.items() if body]
    return "INSERT DATA {\n" + "\n".join(parts) + "\n}"


def _with_base(text: str, base_iri: str | None) -> str:
    """The query or update with a BASE declaration first, when a base IRI is given."""
    return f"BASE <{base_iri}>\n{text}" if base_iri else text


class _ResponseReader(io.RawIOBase):
    """A file-like view of a streamed HTTP body, so big graphs parse as they arrive."""

    def __init__(self, response) -> None:
        self._it = response.iter_bytes(1 << 20)
        self._buf, self._off = b"", 0

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:  # type: ignore[override]
        while self._off >= len(self._buf):
            self._buf = next(self._it, None)
            self._off = 0
            if self._buf is None:
                self._buf = b""
                return 0
        n = min(len(b), len(self._buf) - self._off)
        b[:n] = memoryview(self._buf)[self._off:self._off + n]
        self._off += n
        return n

