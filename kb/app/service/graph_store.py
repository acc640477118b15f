"""The SPARQL 1.1 Graph Store HTTP Protocol at ``/store`` (https://www.w3.org/TR/sparql11-http-rdf-update/).

- **Which graph.** ``/store?default``: the store's own default graph (where an update without
  ``GRAPH`` writes; queries read the union of all graphs, this one is only itself);
  ``/store?graph=IRI``: a named graph (indirect identification); ``/store/ANY/PATH``: the named graph
  whose IRI is that URL (direct identification). Both or neither of ``default`` / ``graph``, another
  parameter or a relative IRI is 400, naming it.
- **GET / HEAD** a graph in any RDF format ``Accept`` names (Turtle without one), streamed by the
  SPARQL pool as a query answer is (bounded, stopped at ``--query-timeout``); 404 for a named graph
  the store does not hold.
- **PUT** replaces a graph (201 when it is new, else 204), **POST** adds to it (multipart/form-data
  too; 201 when new), **DELETE** removes it (204; 404 when absent), **POST /store** makes a new graph
  named under ``/store/`` (201 with its ``Location``). The body's ``Content-Type`` picks
  pyoxigraph's parser (415 for a type it does not read; 400 naming the line of a syntax error).
- **Writes are updates.** Each write is one SPARQL update run by ``KnowledgeBase.update``: tried on a
  staged copy and made only if every observation stays valid under the schema, and refused when it
  would put observation facts outside the observed graph, so a refused write changes nothing.
  They need ``--allow-updates`` and the token (403 otherwise). The KB's own graphs are guarded:
  replacing or deleting the observed graph would empty the robot's memory, so it needs
  ``--allow-drop-all`` as ``DROP ALL`` does; the predicted graph and every other ``urn:linkkb:`` graph
  are written by the KB alone (its reasoners' predictions with their provenance). The schema is not a
  graph of the store (it lives in ``kb.json``), so no request here can change it.
"""

from __future__ import annotations

import uuid
from typing import Any, NamedTuple
from urllib.parse import parse_qsl

from starlette.requests import Request
from starlette.responses import JSONResponse, Response

from linkkb.app.service.core import ServiceError
from linkkb.app.service.sparql_protocol import Query, answer_query, endpoint_iri
from linkkb.ontology import LinkKBError
from linkkb.ontology import namespaces as ns
from linkkb.store.base import DEFAULT_GRAPH, StoreError

ROOT = "/store"
KB_GRAPHS = "urn:linkkb:"
READ_ALL = "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }"


class Target(NamedTuple):
    """The graph a request is about: ``graph`` is an IRI, DEFAULT_GRAPH, or None for the store itself."""

    graph: str | None
    label: str                          # as messages name it


def target(request: Request) -> Target:
    """The graph a Graph Store request names (400 for a request that names it wrongly)."""
    from linkkb.sparql.update import check_graph_iris

    try:
        pairs = parse_qsl(request.scope.get("query_string", b"").decode("utf-8"), keep_blank_values=True,
                          errors="strict")
    except UnicodeDecodeError:
        raise ServiceError(400, "the query string is not UTF-8", "graph") from None
    names = [k for k, _ in pairs]
    extra = sorted(set(names) - {"default", "graph"})
    if extra:
        raise ServiceError(400, f"unknown parameter {extra[0]!r}: a Graph Store request takes ?default or "
                                "?graph=IRI", extra[0])
    direct = request.url.path.rstrip("/") != ROOT
    if len(names) > 1 or (direct and names):
        raise ServiceError(400, "name one graph: ?default, ?graph=IRI, or a URL under /store/ itself", "graph")
    if direct:
        return Target(endpoint_iri(request), f"<{endpoint_iri(request)}>")
    if not names:
        return Target(None, "the graph store")
    if names[0] == "default":
        if pairs[0][1]:
            raise ServiceError(400, "?default takes no value", "default")
        return Target(DEFAULT_GRAPH, "the default graph")
    try:
        iri = check_graph_iris([pairs[0][1]], "graph")[0]
    except LinkKBError as e:
        raise ServiceError(400, f"{e} (a graph is named by an absolute IRI)", "graph") from None
    return Target(iri, f"<{iri}>")


def exists(service: Any, graph: str) -> bool:
    """Whether the store holds ``graph`` (the default graph always exists)."""
    return graph == DEFAULT_GRAPH or bool(service.kb.store.query(f"ASK {{ GRAPH <{graph}> {{ }} }}"))


async def handle(request: Request, service: Any) -> Response:
    """Answer one ``/store`` request (see the module doc)."""
    from starlette.concurrency import run_in_threadpool

    try:
        where = target(request)
        if request.method == "GET":
            return await _read(request, service, where)
        _check_writable(service, where, request.method)
        body = await request.body() if request.method in ("PUT", "POST") else b""
        return await run_in_threadpool(_write, service, request, where, body)
    except ServiceError as e:
        return JSONResponse(status_code=e.status, content={"error": e.message, "field": e.field}, headers=e.headers)


async def _read(request: Request, service: Any, where: Target) -> Response:
    from starlette.concurrency import run_in_threadpool

    if where.graph is None:
        raise ServiceError(400, "name a graph: GET /store?default or /store?graph=IRI (the whole KB: a SPARQL "
                                "CONSTRUCT at /sparql, or linkkb export)", "graph")
    if not await run_in_threadpool(exists, service, where.graph):
        raise ServiceError(404, f"the store holds no graph {where.label}", "graph")
    accept = request.headers.get("accept", "").strip()
    query = Query(READ_ALL, {"default_graph": [where.graph], "named_graphs": []}, endpoint_iri(request),
                  accept if accept and accept != "*/*" else "text/turtle", service.query_timeout)
    return await answer_query(service, query)


def _check_writable(service: Any, where: Target, method: str) -> None:
    if not getattr(service, "allow_updates", False) or not service.token:
        raise ServiceError(403, f"this service accepts no writes ({method} on /store): start it with "
                                "--allow-updates and --token TOKEN, and send 'Authorization: Bearer TOKEN'", "graph")
    graph = where.graph or ""
    if graph == ns.OBSERVED_GRAPH and method in ("PUT", "DELETE") and not getattr(service, "allow_drop_all", False):
        raise ServiceError(403, f"{method} on the observed graph would remove every observation; this service "
                                "refuses it unless started with --allow-drop-all. POST adds observations; remove "
                                "some by name with a SPARQL update (DELETE WHERE { ... })", "graph")
    if graph.startswith(KB_GRAPHS) and graph != ns.OBSERVED_GRAPH:
        raise ServiceError(403, f"{where.label} is written by the KB itself (predictions with their provenance "
                                f"come from its reasoners); write observations to <{ns.OBSERVED_GRAPH}>", "graph")


def _write(service: Any, request: Request, where: Target, body: bytes) -> Response:
    """PUT / POST / DELETE as one checked update, under the service's write lock."""
    from linkkb.app.service.graph_payload import triples_text

    method, graph, created = request.method, where.graph, {}
    if method == "POST" and graph is None:                  # a new graph, named under /store/
        graph = f"{endpoint_iri(request).rstrip('/')}/{uuid.uuid4().hex}"
        created = {"Location": graph}
    if method == "DELETE" and graph is None:
        raise ServiceError(400, "name the graph to delete: /store?default or /store?graph=IRI", "graph")
    data = triples_text(body, request.headers.get("content-type", ""), graph or endpoint_iri(request)) \
        if method != "DELETE" else ""
    with service.write_lock:
        held = exists(service, graph)
        if method == "DELETE" and not held:
            raise ServiceError(404, f"the store holds no graph {where.label}", "graph")
        _update(service, _update_text(method, graph, data))
    if created or (not held and method in ("PUT", "POST")):
        return Response(status_code=201, headers=created)
    return Response(status_code=204)


def _update_text(method: str, graph: str, data: str) -> str:
    """The SPARQL update a write is (``data``: N-Triples lines)."""
    default = graph == DEFAULT_GRAPH
    name = "DEFAULT" if default else f"GRAPH <{graph}>"
    insert = f"INSERT DATA {{ {data} }}" if default else f"INSERT DATA {{ GRAPH <{graph}> {{ {data} }} }}"
    create = "" if default else f"CREATE SILENT GRAPH <{graph}> ; "
    if method == "DELETE":
        return f"CLEAR {name}" if default else f"DROP {name}"
    if method == "PUT":
        return (f"CLEAR SILENT {name} ; " if default else f"DROP SILENT {name} ; ") + create + insert
    return create + insert


def _update(service: Any, text: str) -> None:
    try:
        service.kb.update(text)
    except StoreError as e:
        raise ServiceError(503, str(e)) from None
    except LinkKBError as e:
        text = str(e)
        message = (text.replace("the update was refused", "the write was refused", 1) if "refused" in text
                   else f"the write was refused, nothing changed: {text}")
        raise ServiceError(400, message, "body") from None
