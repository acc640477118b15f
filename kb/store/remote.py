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

import itertools
import os
import re
import tempfile
import time
import uuid
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from linkkb.ontology import DataFormatError, QueryError

from linkkb.store.base import FORMATS, Capabilities, SelectResult, Store, StoreError, oxigraph_value, with_prefixes
from linkkb.store.nquads_body import SpooledBody, insert_data, split_graph, spooled_lines
from linkkb.store.remote_answers import (GRAPH_TYPES, BoundedReader, RemoteResult, media_type, parse_answer,
                                         read_capped, snippet)

STAGING_PREFIX = "urn:linkkb:staging:"
RESULTS_JSON = "application/sparql-results+json"
N_TRIPLES = "application/n-triples"
N_QUADS = "application/n-quads"
MAX_REDIRECTS = 10


class SparqlStore(Store):
    """The KB's store on a remote SPARQL 1.1 endpoint (see the module docstring)."""

    kind = "sparql"
    capabilities = Capabilities(snapshot_reads=True)     # the server isolates its own requests

    def __init__(self, endpoint: str | None = None, update: str | None = None, gsp: str | None = None,
                 auth: tuple[str, str] | None = None, token: str | None = None, timeout: float | None = None,
                 retries: int = 3, chunk_bytes: int = 4 << 20, max_bytes: int = 64 << 20,
                 max_rows: int = 1_000_000, max_graph_bytes: int = 1 << 30) -> None:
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
        if timeout is None:
            try:
                timeout = float(os.environ.get("LINKKB_SPARQL_TIMEOUT") or 30.0)
            except ValueError:
                raise StoreError(f"LINKKB_SPARQL_TIMEOUT={os.environ['LINKKB_SPARQL_TIMEOUT']!r} is not a "
                                 "number of seconds") from None
        self.retries, self.chunk_bytes, self.timeout = max(1, retries), chunk_bytes, timeout
        self.max_bytes, self.max_rows, self.max_graph_bytes = max_bytes, max_rows, max_graph_bytes
        self._quads_ok = True                 # the GSP URL takes N-Quads POSTs (until it refuses one)
        self._union: "bool | None" = None     # whether the default graph is the union (asked once)
        self._client = httpx.Client(auth=auth, headers=headers, timeout=timeout, follow_redirects=True,
                                    max_redirects=MAX_REDIRECTS)

    def options(self) -> dict:
        """The URLs (never the credentials): what ``kb.json`` records to reopen the KB."""
        return {"endpoint": self.query_url, "update": self.update_url, "gsp": self.gsp_url}

    def __repr__(self) -> str:
        return f"SparqlStore({self.query_url!r})"

    # ---- HTTP with a bounded retry -----------------------------------------------------------------
    def _send(self, method: str, url: str, what: str, stream: bool = False, allow: tuple = (),
              deadline: float | None = None, read: bool = False, **kw):
        """One request; connection failures and 5xx answers are retried ``retries`` times with a
        growing pause, then reported naming the URL. A 4xx answer is the store refusing the request:
        reported at once with the store's own message. With ``deadline`` (a ``time.monotonic()``
        value) all tries together end by then. With ``read`` the answer is read whole (at most
        ``max_bytes``, by the deadline) and returned as ``(media type, bytes)``; else the response
        is returned (streamed when ``stream``)."""
        httpx = self._httpx
        last = ""
        for attempt in range(self.retries):
            if attempt:
                time.sleep(0.2 * 2 ** (attempt - 1))
            left = self.timeout if deadline is None else deadline - time.monotonic()
            if left <= 0:
                raise StoreError(f"the SPARQL store at {url} did not answer the {what} within {self.timeout:g} s "
                                 f"({last or 'no answer'}); raise the store's timeout (--endpoint-timeout)")
            try:
                req = self._client.build_request(method, url, timeout=min(self.timeout, left), **kw)
                r = self._client.send(req, stream=True)
                if self._answered(r, url, what, allow):
                    if not read:
                        if not stream:
                            r.read()
                        return r
                    return media_type(r), read_capped(r, url, self.max_bytes, deadline)
            except httpx.TooManyRedirects:
                raise StoreError(f"the SPARQL store at {url} redirects in a loop (more than {MAX_REDIRECTS} "
                                 "redirects); check the endpoint URL") from None
            except httpx.TransportError as e:
                last = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
                continue
            except httpx.HTTPError as e:
                raise StoreError(f"the SPARQL store at {url} cannot be used: {type(e).__name__}: {e}") from None
            last = f"HTTP {r.status_code}: {_body(r)}"
            r.close()
        raise StoreError(f"the SPARQL store at {url} does not answer ({self.retries} tries): {last}")

    def _answered(self, r, url: str, what: str, allow: tuple) -> bool:
        """Whether ``r`` is the answer (True), a failure worth another try (False, 5xx), or raise."""
        if r.status_code in allow or 200 <= r.status_code < 300:
            return True
        if r.status_code >= 500:
            return False
        text = _body(r)
        r.close()
        if r.status_code in (401, 403):
            raise StoreError(f"the SPARQL store at {url} refused the credentials (HTTP {r.status_code}): "
                             f"{text}; set auth/token or LINKKB_SPARQL_USER/PASSWORD/TOKEN")
        cls = QueryError if r.status_code == 400 else StoreError
        raise cls(f"the SPARQL store at {url} rejected the {what} (HTTP {r.status_code}): {text}")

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
                    body, graph = split_graph(line)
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
                    self._update(insert_data(chunk))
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
            body = SpooledBody(itertools.chain(head, rest), spool, check)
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
            self._add_staged(spooled_lines(spool), check)
            return body.count

    def _try_post(self, content) -> "str | None":
        """POST ``content`` (bytes or an iterator of them) as N-Quads: "" when stored, "HTTP <code>:
        <body>" when the store answered otherwise, None when the connection failed."""
        httpx = self._httpx
        try:
            req = self._client.build_request("POST", self.gsp_url, content=content, headers={"Content-Type": N_QUADS})
            r = self._client.send(req, stream=True)
        except httpx.TransportError:
            return None
        except httpx.HTTPError as e:
            raise StoreError(f"the SPARQL store at {self.gsp_url} cannot take the graph store write: "
                             f"{type(e).__name__}: {e}") from None
        if r.status_code < 300:
            r.close()
            return ""
        if r.status_code in (401, 403):
            raise StoreError(f"the SPARQL store at {self.gsp_url} refused the credentials (HTTP {r.status_code}): "
                             f"{_body(r)}; set auth/token or LINKKB_SPARQL_USER/PASSWORD/TOKEN")
        return f"HTTP {r.status_code}: {_body(r)}"

    def _retry_post(self, body: "SpooledBody", spool, last: str) -> str:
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
            self._update(insert_data({staging[g]: body for g, body in chunk.items()}))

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
        """A local in-memory copy of every graph of the store (staging graphs left out), on which
        the KB tries an update before making it here; it reads the whole store, once per update."""
        return self._local_copy(self.graph_names())

    def _local_copy(self, graphs: Iterable[str]) -> Store:
        import pyoxigraph as ox

        from linkkb.store.oxigraph_store import OxigraphStore

        local = OxigraphStore()
        for g in graphs:
            graph = ox.NamedNode(g)
            local.add_quads(ox.Quad(t.subject, t.predicate, t.object, graph) for t in self._graph_terms(g))
        return local

    def graph_names(self) -> list[str]:
        """The IRIs of the store's named graphs (without the KB's staging graphs)."""
        rows = self.query("SELECT DISTINCT ?g WHERE { GRAPH ?g { ?s ?p ?o } }")
        return sorted(str(r["g"]) for r in rows if not str(r["g"]).startswith(STAGING_PREFIX))

    def default_dataset(self) -> "list[str] | None":
        """For a store whose default graph is not the union of its named graphs (asked once, see
        :meth:`union_default_graph`): its named graphs, which the KB then sends as the dataset of a
        user query that names none, with a warning once; None for a store that needs none."""
        if self._union is None:
            self._union = self.union_default_graph()
            if not self._union:
                import warnings

                warnings.warn(f"the SPARQL store at {self.query_url} does not make its default graph the union "
                              "of its named graphs, so a query without GRAPH would see nothing; linkkb sends "
                              "the store's named graphs as each query's dataset (default-graph-uri). Configure "
                              "the store for other clients: oxigraph serve --union-default-graph, Fuseki "
                              "tdb2:unionDefaultGraph true (docs/stores.md)")
        return None if self._union else self.graph_names()

    def union_default_graph(self) -> bool:
        """Whether a triple of a named graph is seen in the default graph (True when no named graph
        holds a triple with an IRI subject: then there is nothing to miss)."""
        rows = self.query("SELECT ?s ?p WHERE { GRAPH ?g { ?s ?p ?o FILTER(isIRI(?s)) } } LIMIT 1")
        if not rows:
            return True
        return bool(self.query(f"ASK {{ <{rows[0]['s']}> <{rows[0]['p']}> ?o }}"))

    # ---- reading ----------------------------------------------------------------------------------
    def query_terms(self, sparql: str, functions: "dict | None" = None, default_graph: Sequence[str] | None = None,
                    named_graphs: Sequence[str] | None = None, base_iri: str | None = None):
        """The store's answer parsed by pyoxigraph (SPARQL JSON results or N-Triples); the protocol
        dataset travels as ``default-graph-uri`` / ``named-graph-uri``."""
        data: dict[str, object] = {"query": with_prefixes(_with_base(sparql, base_iri))}
        if default_graph is not None or named_graphs is not None:
            data.update({"default-graph-uri": list(default_graph or ()), "named-graph-uri": list(named_graphs or ())})
        ctype, body = self._send("POST", self.query_url, "query", data=data, read=True,
                                 deadline=time.monotonic() + self.timeout,
                                 headers={"Accept": f"{RESULTS_JSON}, {N_TRIPLES};q=0.9"})
        answer = parse_answer(body, ctype, self.query_url, self.max_rows)
        if isinstance(answer, SelectResult):
            foreign = [v for v in answer.variables if not re.search(rf"[?$]{re.escape(v)}\b", sparql)]
            if foreign:
                raise StoreError(f"the SPARQL store at {self.query_url} answered with variables the query does "
                                 f"not have ({', '.join('?' + v for v in foreign)}); is it a SPARQL 1.1 endpoint?")
        return answer

    def query(self, sparql: str, functions: "dict | None" = None):
        answer = self.query_terms(sparql)
        if isinstance(answer, SelectResult):
            return RemoteResult(self.query_url, answer.variables,
                                ({n: None if row.get(n) is None else oxigraph_value(row[n]) for n in answer.variables}
                                 for row in answer))
        if isinstance(answer, bool):
            return answer
        return [(oxigraph_value(t.subject), oxigraph_value(t.predicate), oxigraph_value(t.object)) for t in answer]

    def _graph_stream(self, r, url: str, deadline: float) -> Iterator:
        """The triples of a streamed graph answer as pyoxigraph terms, parsed as they arrive (at
        most ``max_graph_bytes``, complete by ``deadline``); an answer that is not RDF is refused with its start."""
        import pyoxigraph as ox

        fmt = GRAPH_TYPES.get(media_type(r) or "application/n-triples")
        try:
            if fmt is None:
                raise StoreError(f"the SPARQL store at {url} answered a graph read with {media_type(r)}, not "
                                 f"RDF (is it a SPARQL endpoint?): {snippet(_start(r))}")
            try:
                for t in ox.parse(BoundedReader(r, url, self.max_graph_bytes, deadline), format=getattr(ox.RdfFormat, fmt)):
                    yield t
            except SyntaxError as e:
                raise StoreError(f"the SPARQL store at {url} sent invalid {fmt.replace('_', '-')}: {e}") from None
        finally:
            r.close()

    def triples(self, graph: str) -> Iterator[tuple[str, str, object]]:
        """Every triple of a named graph, streamed (GSP GET, else a CONSTRUCT query)."""
        for t in self._graph_terms(graph, gsp=True):
            yield str(oxigraph_value(t.subject)), str(oxigraph_value(t.predicate)), oxigraph_value(t.object)

    def _graph_terms(self, graph: str, gsp: bool = False) -> Iterator:
        """The triples of a named graph as pyoxigraph terms, parsed as they stream in (a GSP GET
        when ``gsp`` and there is a GSP URL, else a CONSTRUCT query), complete within ``timeout``."""
        deadline = time.monotonic() + self.timeout
        if gsp and self.gsp_url:
            r = self._send("GET", self.gsp_url, "graph read", stream=True, allow=(404,), deadline=deadline,
                           params={"graph": graph},
                           headers={"Accept": N_TRIPLES})
            if r.status_code == 404:              # GSP: a graph that does not exist
                r.close()
                return
            yield from self._graph_stream(r, self.gsp_url, deadline)
            return
        r = self._send("POST", self.query_url, "query", stream=True, deadline=deadline,
                       data={"query": f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{graph}> {{ ?s ?p ?o }} }}"},
                       headers={"Accept": N_TRIPLES})
        yield from self._graph_stream(r, self.query_url, deadline)

    def count(self, graph: str | None = None) -> int:
        where = f"GRAPH <{graph}> {{ ?s ?p ?o }}" if graph else "GRAPH ?g { ?s ?p ?o }"
        n = self.query(f"SELECT (COUNT(*) AS ?n) WHERE {{ {where} }}")[0]["n"]
        if not isinstance(n, int) or isinstance(n, bool):
            raise StoreError(f"the SPARQL store at {self.query_url} answered a COUNT with {n!r}, not a number")
        return n

    def dump(self, path: str | Path, fmt: str, graphs: Sequence[str]) -> None:
        """Write the graphs to a file. The line formats (N-Quads, N-Triples) are written as the triples
        arrive, so memory stays flat whatever the store sends; the others are read into a local
        Oxigraph store first (their serializers group by subject)."""
        if fmt not in FORMATS:
            raise DataFormatError(f"unknown RDF export format {fmt!r}; use one of {', '.join(FORMATS)}")
        if fmt in ("nq", "nt"):
            import pyoxigraph as ox

            from linkkb.store.base import output

            with output(path) as f:
                for g in graphs:
                    graph = ox.NamedNode(g)
                    terms = self._graph_terms(g)
                    items = ((ox.Quad(t.subject, t.predicate, t.object, graph) for t in terms) if fmt == "nq"
                             else (ox.Triple(t.subject, t.predicate, t.object) for t in terms))
                    ox.serialize(items, f, format=ox.RdfFormat.N_QUADS if fmt == "nq" else ox.RdfFormat.N_TRIPLES)
            return
        local = self._local_copy(graphs)
        local.dump(path, fmt, graphs)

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
def _start(r, limit: int = 1 << 16) -> bytes:
    """At most ``limit`` bytes of a (streamed) body: an error page is read no further."""
    data = b""
    try:
        for part in r.iter_bytes(4096):
            data += part
            if len(data) >= limit:
                break
    except Exception:  # noqa: BLE001 - a broken body is reported as such
        pass
    return data[:limit]


def _body(r) -> str:
    """The start of an error answer's body on one line, for a message."""
    data = _start(r)
    if not data:
        return "(empty body)"
    text = " ".join(data.decode("utf-8", "replace").split())
    return text[:500] + ("..." if len(text) > 500 else "")


def _with_base(text: str, base_iri: str | None) -> str:
    """The query or update with a BASE declaration first, when a base IRI is given."""
    return f"BASE <{base_iri}>\n{text}" if base_iri else text
