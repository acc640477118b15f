"""The SPARQL 1.1 Protocol at ``/sparql`` (https://www.w3.org/TR/sparql11-protocol/): requests
read strictly, answers negotiated, written by pyoxigraph.

- **Operations.** Query by ``GET ?query=``, ``POST`` form (``query=``) or ``POST
  application/sparql-query``; update by ``POST`` form (``update=``) or ``POST
  application/sparql-update``. Exactly one ``query`` or one ``update``: two of either, or both, are
  400. An update by GET is 400. Any other content type is 415.
- **Bodies are UTF-8**: a ``charset`` other than UTF-8, or bytes that are not UTF-8, get 400 naming it.
- **Dataset.** ``default-graph-uri`` / ``named-graph-uri`` (queries) replace the query's own FROM /
  FROM NAMED; ``using-graph-uri`` / ``using-named-graph-uri`` (updates) become USING / USING NAMED
  (a conflict with the update's own USING / WITH is 400). A parameter of the other operation is 400
  by name, never ignored.
- **Base IRI.** Relative IRIs resolve against the endpoint's own URL.
- **Answers.** ``Accept`` picks the format: SELECT / ASK as SPARQL JSON, XML, CSV or TSV; CONSTRUCT /
  DESCRIBE as Turtle, N-Triples, N-Quads, TriG, RDF/XML or JSON-LD. No acceptable type: 406 with the
  list. Without ``Accept`` (or ``*/*``): JSON, and N-Triples for graphs.
- **Updates** need the service started with ``--allow-updates`` (and a token); they run through
  ``KnowledgeBase.update``, which refuses LOAD / SERVICE and any update leaving an observation invalid.
"""

from __future__ import annotations

import asyncio
import io
import time
from typing import Any, NamedTuple
from urllib.parse import parse_qsl

from starlette.requests import Request
from starlette.responses import JSONResponse, Response

from linkkb.app.service.core import ServiceError
from linkkb.ontology import LinkKBError
from linkkb.sparql.results import format_names, serialize
from linkkb.store.base import StoreError

FORM = "application/x-www-form-urlencoded"
QUERY_TYPE = "application/sparql-query"
UPDATE_TYPE = "application/sparql-update"
QUERY_DATASET = ("default-graph-uri", "named-graph-uri")
UPDATE_DATASET = ("using-graph-uri", "using-named-graph-uri")
#: Extra names clients send for a format (beside pyoxigraph's own media types).
ALIASES = {"application/json": "json", "application/xml": "xml", "text/xml": "xml", "text/plain": "nt",
           "application/x-turtle": "ttl", "application/turtle": "ttl"}
#: Without a preference: the first of these that the answer can be written in.
DEFAULTS = ("json", "nt")


class ProtocolError(ServiceError):
    """A request the protocol refuses: answered as ``{"error", "field"}`` with ``status``."""


def _params(raw: bytes, where: str) -> list[tuple[str, str]]:
    """Name/value pairs of a URL query string or a form body, decoded as UTF-8 (strictly)."""
    try:
        return parse_qsl(raw.decode("utf-8"), keep_blank_values=True, encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        raise ProtocolError(400, f"the {where} is not UTF-8 (raw or percent-encoded)", where) from None


def _text(raw: bytes, ctype_header: str) -> str:
    """A direct POST body as text: UTF-8 only, as the protocol requires."""
    params = [p.strip() for p in ctype_header.split(";")[1:]]
    for p in params:
        key, _, value = p.partition("=")
        if key.strip().lower() == "charset" and value.strip().strip('"').lower() not in ("utf-8", "utf8"):
            raise ProtocolError(400, f"charset={value.strip()} is not supported: a SPARQL body must be UTF-8",
                                "content-type")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ProtocolError(400, f"the body is not UTF-8 (byte {e.start}): a SPARQL body must be UTF-8",
                            "body") from None


async def read_request(request: Request) -> tuple[str, str, dict[str, list[str]]]:
    """(``"query"`` or ``"update"``, its text, every parameter by name) of a protocol request."""
    params = _params(request.scope.get("query_string", b""), "query string")
    ctype_header = request.headers.get("content-type", "")
    ctype = ctype_header.split(";")[0].strip().lower()
    if request.method == "POST":
        raw = await request.body()
        if ctype == FORM:
            params += _params(raw, "form body")
        elif ctype in (QUERY_TYPE, UPDATE_TYPE):
            params.append(("query" if ctype == QUERY_TYPE else "update", _text(raw, ctype_header)))
        else:
            raise ProtocolError(415, f"unsupported content type {ctype or '(none)'!r}: use {QUERY_TYPE}, "
                                     f"{UPDATE_TYPE} or {FORM}", "content-type")
    by_name: dict[str, list[str]] = {}
    for k, v in params:
        by_name.setdefault(k, []).append(v)
    queries, updates = by_name.get("query", []), by_name.get("update", [])
    if request.method != "POST" and updates:
        raise ProtocolError(400, f"an update must be sent by POST, never {request.method}", "update")
    if len(queries) + len(updates) != 1:
        if queries and updates:
            raise ProtocolError(400, "the request holds both a query and an update; send one", "query")
        name = "query" if queries or not updates else "update"
        if not queries and not updates:
            raise ProtocolError(400, "the request holds no query (GET ?query=... or POST) and no update", "query")
        raise ProtocolError(400, f"the request holds {len(by_name[name])} {name} values; send exactly one", name)
    kind = "query" if queries else "update"
    wrong = UPDATE_DATASET if kind == "query" else QUERY_DATASET
    for name in wrong:
        if name in by_name:
            right = "updates" if kind == "query" else "queries"
            raise ProtocolError(400, f"{name} is for {right}; this request is a {kind}", name)
    return kind, (queries or updates)[0], by_name


def _accepted(header: str) -> list[tuple[float, int, str]]:
    """(q, specificity, media type) of each Accept entry, best first."""
    out = []
    for i, part in enumerate(header.split(",")):
        fields = [f.strip() for f in part.split(";")]
        media = fields[0].lower()
        if not media:
            continue
        q = 1.0
        for f in fields[1:]:
            k, _, v = f.partition("=")
            if k.strip().lower() == "q":
                try:
                    q = float(v)
                except ValueError:
                    q = 0.0
        specific = 0 if media == "*/*" else 1 if media.endswith("/*") else 2
        out.append((q, specific, i, media))
    out.sort(key=lambda e: (-e[0], -e[1], e[2]))
    return [(q, s, m) for q, s, _, m in out]


def negotiate(accept: str, result: Any) -> str:
    """The short format name to answer ``result`` in for an ``Accept`` header (406 if none fits)."""
    graph = not (isinstance(result, bool) or hasattr(result, "variables"))
    return negotiate_formats(accept, format_names(result), graph)


def negotiate_formats(accept: str, formats: dict[str, str], graph: bool) -> str:
    """The short name, among ``formats`` (short name -> media type), that an ``Accept`` header
    prefers for an answer (a graph when ``graph``); 406 if none fits."""
    by_type = {m.split(";")[0].strip(): k for k, m in formats.items()}
    aliases = {**ALIASES, "application/json": "jsonld"} if graph else ALIASES     # JSON graphs: JSON-LD
    by_type.update({m: k for m, k in aliases.items() if k in formats})
    preferred = [k for k in DEFAULTS if k in formats] + list(formats)
    entries = _accepted(accept) if accept.strip() else [(1.0, 0, "*/*")]
    refused = {m for q, _, m in entries if q <= 0}
    for q, specific, media in entries:
        if q <= 0:
            continue
        if specific == 2 and media in by_type:
            return by_type[media]
        if specific < 2:
            major = media.split("/")[0]
            for k in preferred:
                full = formats[k].split(";")[0].strip()
                if full not in refused and (specific == 0 or full.startswith(major + "/")):
                    return k
    what = "a graph" if graph else "a SELECT or ASK answer"
    types = ", ".join(dict.fromkeys(m.split(";")[0].strip() for m in formats.values()))
    raise ProtocolError(406, f"none of the accepted types ({accept}) can hold {what}; this endpoint writes it "
                             f"as: {types}", "accept")


def _error(e: ServiceError) -> JSONResponse:
    return JSONResponse(status_code=e.status, content={"error": e.message, "field": e.field}, headers=e.headers)


def endpoint_iri(request: Request) -> str:
    """The URL of the endpoint itself (no query string): the base IRI of relative IRIs."""
    url = request.url
    return f"{url.scheme}://{url.netloc}{url.path}"


async def handle(request: Request, service: Any) -> Response:
    """Answer one ``/sparql`` request for ``service`` (its ``kb``, ``queries`` pool, ``read_lock``,
    ``write_lock``, ``token``, ``allow_updates`` and ``query_timeout``)."""
    from starlette.concurrency import run_in_threadpool

    try:
        if request.method == "GET" and not request.scope.get("query_string"):
            return _description(request, service)
        kind, text, params = await read_request(request)
        if kind == "update":
            if not getattr(service, "allow_updates", False) or not service.token:
                raise ProtocolError(403, "this service accepts no SPARQL update: start it with --allow-updates "
                                         "and --token TOKEN, and send 'Authorization: Bearer TOKEN'", "update")
            check_emptying(text, getattr(service, "allow_drop_all", False))
            await run_in_threadpool(_update, service, text, params, endpoint_iri(request))
            return Response(status_code=204)
        limit = time_limit(params, request.headers, service.query_timeout)
        query = Query(text, dataset(params), endpoint_iri(request), request.headers.get("accept", ""), limit)
        return await answer_query(service, query)
    except ServiceError as e:
        return _error(e)


def _description(request: Request, service: Any) -> Response:
    """The endpoint's SPARQL 1.1 Service Description (Turtle unless ``Accept`` asks for another graph format)."""
    import pyoxigraph as ox

    from linkkb.app.service.service_description import describe
    from linkkb.sparql.results import GRAPH_FORMATS

    accept = request.headers.get("accept", "").strip()
    formats = {k: getattr(ox.RdfFormat, a).media_type for k, a in GRAPH_FORMATS.items()}
    fmt = negotiate_formats(accept if accept and accept != "*/*" else "text/turtle", formats, graph=True)
    return describe(endpoint_iri(request), bool(getattr(service, "allow_updates", False) and service.token), fmt)


def check_emptying(update: str, allowed: bool) -> None:
    """403 for ``DROP ALL`` / ``CLEAR ALL`` (``SILENT`` or not) unless the service was started with
    ``--allow-drop-all``: one word would empty the robot's memory, observations and predictions."""
    from linkkb.sparql.guard import keywords

    words = [w for w in keywords(update) if w != "SILENT"]
    for first, second in zip(words, words[1:]):
        if first in ("DROP", "CLEAR") and second == "ALL" and not allowed:
            raise ProtocolError(403, f"{first} ALL would empty the KB (every observation and prediction); this "
                                     "service refuses it unless started with --allow-drop-all. Remove what you "
                                     "mean by name (DROP GRAPH <...>, DELETE WHERE { ... })", "update")


def time_limit(params: dict[str, list[str]], headers: Any, server_limit: float) -> float:
    """The seconds a query may run: the server's ``--query-timeout``, or less when the request asks
    (a ``timeout`` parameter or an ``X-Query-Timeout`` header, in seconds)."""
    given = params.get("timeout", []) + ([headers["x-query-timeout"]] if "x-query-timeout" in headers else [])
    limit = server_limit
    for text in given:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not 0 < value < float("inf"):
            raise ProtocolError(400, f"timeout={text[:40]!r} is not a number of seconds above 0", "timeout")
        limit = min(limit, value)
    return limit


def dataset(params: dict[str, list[str]]) -> dict[str, Any]:
    """The protocol dataset of a query request, as ``kb.sparql`` arguments (400 for a bad graph IRI)."""
    from linkkb.sparql.update import check_graph_iris

    if not any(name in params for name in QUERY_DATASET):
        return {}
    try:
        return {"default_graph": check_graph_iris(params.get("default-graph-uri", []), "default-graph-uri"),
                "named_graphs": check_graph_iris(params.get("named-graph-uri", []), "named-graph-uri")}
    except LinkKBError as e:
        raise ProtocolError(400, str(e), "default-graph-uri") from None


class Query(NamedTuple):
    """One query request: its text, dataset, base IRI, Accept header and time limit in seconds."""

    text: str
    dataset: dict
    base: str
    accept: str
    limit: float


def too_long(limit: float) -> ProtocolError:
    return ProtocolError(503, f"the SPARQL query ran longer than its limit of {limit:g} s and was stopped; "
                              "narrow it, or allow more (a timeout parameter up to the server's --query-timeout)")


async def answer_query(service: Any, query: Query) -> Response:
    """The query answered by the service's pool (:mod:`.query_pool`), streamed from its first chunk;
    a query whose work is bounded by its small LIMIT (:func:`linkkb.sparql.streaming.bounded_scan`)
    is answered at once, on the event loop: the hand-over to a pool thread and back would cost
    more than the query."""
    from starlette.responses import StreamingResponse

    from linkkb.app.service.query_pool import ChunkStream, Stopped
    from linkkb.sparql.streaming import bounded_scan

    if bounded_scan(query.text) and service.kb.store.capabilities.lazy_answers:
        return _answered_here(service, query)
    stream = ChunkStream(asyncio.get_running_loop(), time.monotonic() + query.limit)
    service.queries.submit(lambda: produce(service, query, stream))
    try:
        kind, value = await stream.get()
    except Stopped:
        raise too_long(query.limit) from None
    if kind == "error":
        raise value
    if kind == "whole":
        return Response(value[1], media_type=value[0], headers={"Vary": "Accept"})
    return StreamingResponse(_body(stream, query.limit), media_type=value, headers={"Vary": "Accept"})


async def _body(stream: Any, limit: float) -> Any:
    from linkkb.app.service.query_pool import AnswerCut, Stopped

    try:
        while True:
            try:
                kind, value = await stream.get()
            except Stopped:
                raise AnswerCut(f"the SPARQL answer ran past its limit of {limit:g} s and was cut") from None
            if kind == "data":
                yield value
            elif kind == "end":
                return
            else:
                raise AnswerCut(f"the SPARQL answer failed after it started: {value}")
    finally:
        stream.cancel()


def produce(service: Any, query: Query, stream: Any) -> None:
    """On a pool thread: the answer written to ``stream`` (its media type, its chunks, its end), or the
    error. A query the engine answers row by row is streamed from the engine; one that does all its
    work before its first row, or a store without lazy answers, is answered whole by
    :func:`_stoppable_query` (a forked worker, killed at the deadline)."""
    from linkkb.app.service.query_pool import Stopped
    from linkkb.sparql.streaming import finishes_before_first_row

    try:
        stream.check()                                   # the deadline passed while it waited
        if finishes_before_first_row(query.text) or not service.kb.store.capabilities.lazy_answers:
            response = _stoppable_query(service, query, stream.deadline)
            stream.start(response.media_type)
            stream.write(response.body)
        else:
            with service.read_lock:
                _write_lazy(service, query, stream)
        stream.end()
    except Stopped:
        pass                                             # nobody waits for it any more
    except ServiceError as e:
        stream.fail(e)
    except Exception as e:  # noqa: BLE001 - the client gets it as an error, the pool thread goes on
        if not stream.cancelled:
            stream.fail(ServiceError(500, f"the query failed: {e}"))


def _write_lazy(service: Any, query: Query, output: Any) -> None:
    """The engine's lazy answer written to ``output`` (its ``start`` told the media type first)."""
    from linkkb.sparql.streaming import format_names as lazy_formats, is_graph, lazy_query, write_answer

    try:
        answer = lazy_query(service.kb.facts, query.text, base_iri=query.base, **query.dataset)
    except StoreError as e:
        raise ProtocolError(503, str(e)) from None
    except LinkKBError as e:
        raise ProtocolError(400, str(e), "query") from None
    try:
        formats = lazy_formats(answer)
        fmt = negotiate_formats(query.accept, formats, is_graph(answer))
        output.start(formats[fmt])
        write_answer(answer, fmt, output)
    finally:
        # pyoxigraph's answers belong to this thread: an error's traceback, handed to the event loop,
        # must not keep the answer alive in its frame (it cannot be dropped on another thread)
        del answer


class _Buffer(io.BytesIO):
    media_type = "application/octet-stream"

    def start(self, media_type: str) -> None:
        self.media_type = media_type


def _answered_here(service: Any, query: Query) -> Response:
    with service.read_lock:
        out = _Buffer()
        _write_lazy(service, query, out)
    return Response(out.getvalue(), media_type=out.media_type, headers={"Vary": "Accept"})


def _stoppable_query(service: Any, query: Query, deadline: float) -> Response:
    """The query answered whole in a worker process that is killed at ``deadline`` (503)."""
    from linkkb.app.service.workers import run_stoppable

    return run_stoppable(lambda: _query(service, query), query.limit, service.write_lock, "the SPARQL query",
                         fork=service.forks, deadline=deadline)


def _query(service: Any, query: Query) -> Response:
    try:
        with service.read_lock:
            # a worker process is the time limit; a remote store's query keeps the store's own
            timeout = None if service.forks else query.limit
            result = service.kb.sparql(query.text, terms=True, base_iri=query.base, timeout=timeout, **query.dataset)
    except StoreError as e:
        raise ProtocolError(503, str(e)) from None
    except LinkKBError as e:
        raise ProtocolError(400, str(e), "query") from None
    fmt = negotiate(query.accept, result)
    media = format_names(result)[fmt]
    return Response(serialize(result, fmt), media_type=media, headers={"Vary": "Accept"})


def _update(service: Any, text: str, params: dict[str, list[str]], base: str) -> None:
    try:
        with service.write_lock:
            service.kb.update(text, using_graphs=params.get("using-graph-uri", []),
                              using_named_graphs=params.get("using-named-graph-uri", []), base_iri=base)
    except StoreError as e:
        raise ProtocolError(503, str(e)) from None
    except LinkKBError as e:
        raise ProtocolError(400, f"the update was refused: {e}" if not str(e).startswith("the update") else str(e),
                            "update") from None
