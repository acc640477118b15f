"""The KB as an HTTP service for planners in any language (FastAPI on uvicorn; ``linkkb serve``).

Endpoints (the OpenAPI document is at ``/openapi.json``, browsable at ``/docs``):

==========================  =========================================================================
``GET  /health``            liveness (never needs the token)
``GET  /metrics``           Prometheus text: requests, latency, asks, ask batch sizes, observations
``POST /observations``      add observations (one transaction per request; ``Idempotency-Key``)
``GET  /observations``      stored observations (``object_id``, ``latest``, ``limit``, ``offset``)
``POST /ask``               a query: ``known`` + ``target`` (or an English ``command``) -> distribution
``POST /search``            object search: ranked places (the schema's search targets) for a description
``POST /find``              known objects that fit a description now, and where to look
``GET|POST /sparql``        SPARQL 1.1 protocol (``sparql_protocol``); updates need --allow-updates + token
``/store``                  Graph Store HTTP Protocol (``graph_store``): GET/HEAD/PUT/POST/DELETE a graph
``GET  /reasoners``         registered reasoners
``POST /train``             train a reasoner on the KB (stored in the KB folder when there is one)
``POST /reload``            load a reasoner's model from the KB folder's ``models/``
``GET  /``                  the console page (``routes_console``: objects, ask, home, SPARQL, health)
==========================  =========================================================================

The routers, one module each: ``routes_meta`` (health, metrics, reasoners), ``routes_observations``,
``routes_ask`` (ask, search), ``routes_find``, ``routes_sparql``, ``routes_store``, ``routes_models`` (train, reload).

Concurrency: uvicorn runs one event loop; KB calls run in worker threads. Writes (observe, train's
swap, reload, SPARQL update) take one lock, so each request is one store transaction and no two
interleave; reads run beside them (Oxigraph reads see a consistent snapshot; the rdflib store is not
thread-safe, so there reads take the lock too). Concurrent asks are **micro-batched**: while one batch
is being answered, new asks queue, and the next batch answers them all with one ``ask_many`` (one
``predict`` per chain step), so a single client waits for nobody and many clients share the work.
Two short paths skip the hand-over to a thread where it would cost more than the work: a small ask
batch whose model is in memory is answered on the event loop (``batching``), and so is a SPARQL
query of one triple pattern with a small LIMIT (``linkkb.sparql.streaming.bounded_scan``), whose
work the limit bounds. ``/sparql`` itself is served by a pure ASGI handler inside the token and
payload checks, past FastAPI's routing (``routes_sparql.SparqlFastPath``); so is a simple ``/ask``
(one target, hard knowns), validated by the route's own model (``ask_fast_path``).

No request stalls the others (:mod:`.workers`): a SPARQL query, and an ask with several targets or
soft evidence, runs in a forked worker process (at most two joint asks at a time), which is killed
at ``--query-timeout`` (503), so it stops using CPU at once and the batch of simple asks never waits
for it. A joint ask enumerates every combination of its targets' values, so one over more than
``--max-joint`` combinations (default 100,000: room x location x material x shape fits, five roles
do not) is refused with 422 naming the budget and a smaller query.

Security: with a token (``--token`` / ``LINKKB_SERVE_TOKEN``) every endpoint except ``/health`` needs
``Authorization: Bearer TOKEN`` (401 otherwise); binding to anything but loopback requires one. A
SPARQL update needs ``--allow-updates`` and the token, even on loopback; CORS is off unless
``--cors ORIGIN`` (``http_options``). The ``Host`` header must name the served address
(on loopback only ``127.0.0.1``, ``localhost``, ``::1``, so a web page that rebinds its DNS name to
loopback gets 400), or a name given with ``--allow-host``. ``/reload`` loads only folders inside the
KB's ``models/`` (403 otherwise). Bodies over ``max_body`` bytes get 413; malformed bodies 422 with
JSON naming the field (``{"error": "...", "field": "observations.0.properties"}``); numbers and flags
are strict (``{"seed": false}`` is a 422). Every error, 404 and 405 included, has that body, and the
OpenAPI document lists each status an endpoint answers.
"""

from __future__ import annotations

import json
import os
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from linkkb.ontology import LinkKBError
from linkkb.reasoners.contract import ReasonerFailure
from linkkb.store.base import StoreError

from linkkb.app.service.batching import AskBatcher
from linkkb.app.service.core import (DEFAULT_MAX_BODY, DEFAULT_MAX_JOINT, DEFAULT_QUERY_TIMEOUT, LOOPBACK, TOKEN_ENV, Service,
                   ServiceError, allowed_hosts)
from linkkb.app.service.guard import Guard
from linkkb.app.service.listen import AccessLog
from linkkb.app.service.query_pool import QueryPool

__all__ = ["DEFAULT_MAX_BODY", "TOKEN_ENV", "Service", "ServiceError", "check_bind", "check_token", "create_app",
           "serve"]


def check_bind(host: str, token: str | None) -> None:
    """Refuse to serve beyond loopback without a token."""
    if host not in LOOPBACK and not token:
        raise LinkKBError(f"binding to {host} (not loopback) needs a token: --token TOKEN or {TOKEN_ENV}=TOKEN")


_TYPE_TAGS = {"str", "int", "float", "bool", "list", "dict", "tuple", "none", "is-instance"}


def _field(loc: Any) -> str:
    """A validation error's field as the client wrote it: ``observations.0.object_id``, without the
    request part (body, query, header) or the union member pydantic tried (``constrained-str``)."""
    parts = [str(x) for x in loc]
    if parts and parts[0] in ("body", "query", "header", "path"):
        parts = parts[1:]
    for i, part in enumerate(parts):
        if "[" in part or part.lower() in _TYPE_TAGS or part.startswith(("constrained-", "function-")):
            parts = parts[:i]
            break
    return ".".join(parts) or "body"


def _add_error_handlers(app: FastAPI) -> None:
    """Every error is JSON ``{"error": message, "field": field}``."""

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = exc.errors()
        fields = [_field(e.get("loc", ())) for e in errors]
        field = fields[0] if fields else "body"
        why = list(dict.fromkeys(e.get("msg", "invalid") for e, f in zip(errors, fields) if f == field))
        message = f"{field}: {' or '.join(why[:4]) or 'invalid'}"
        return JSONResponse(status_code=422, content={"error": message, "field": field,
                                                      "detail": json.loads(json.dumps(errors, default=str),
                                                                            parse_constant=str)})   # NaN: "NaN"

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        headers = dict(exc.headers or {})
        if exc.status_code == 405:              # every method of the path, not only one route's
            methods = app.openapi()["paths"].get(request.url.path, {})
            headers["Allow"] = ", ".join(sorted(m.upper() for m in methods))
        message = {404: f"no endpoint {request.url.path[:200]!r}; see /openapi.json",
                   405: f"{request.method} is not allowed on {request.url.path}; use {headers.get('Allow', '')}"
                   }.get(exc.status_code, str(exc.detail))
        return JSONResponse(status_code=exc.status_code, content={"error": message, "field": None},
                            headers=headers)

    @app.exception_handler(ServiceError)
    async def _service_error(request: Request, exc: ServiceError) -> JSONResponse:
        return JSONResponse(status_code=exc.status, content={"error": exc.message, "field": exc.field},
                            headers=exc.headers)

    @app.exception_handler(StoreError)
    async def _store_error(request: Request, exc: StoreError) -> JSONResponse:
        return JSONResponse(status_code=503, content={"error": str(exc), "field": None})

    @app.exception_handler(ReasonerFailure)
    async def _reasoner_failure(request: Request, exc: ReasonerFailure) -> JSONResponse:
        return JSONResponse(status_code=500, content={"error": str(exc), "field": "reasoner"})

    @app.exception_handler(LinkKBError)
    async def _kb_error(request: Request, exc: LinkKBError) -> JSONResponse:
        return JSONResponse(status_code=422, content={"error": str(exc), "field": None})


def create_app(kb: Any, reasoner: str | None = None, token: str | None = None, max_body: int = DEFAULT_MAX_BODY,
               hosts: frozenset[str] | None = None, query_timeout: float = DEFAULT_QUERY_TIMEOUT,
               max_joint: int = DEFAULT_MAX_JOINT, allow_updates: bool = False, cors: tuple[str, ...] = (),
               workers: int | None = None, queue: int | None = None, allow_drop_all: bool = False) -> FastAPI:
    """The FastAPI app serving ``kb``. ``token``: required on every endpoint but /health when set;
    ``allow_updates``: accept SPARQL updates (with the token); ``cors``: browser origins allowed;
    ``hosts``: the names a request's Host header may give (None: any); ``query_timeout``: seconds a
    SPARQL query or a joint ask may run before it is stopped; ``max_joint``: the most value
    combinations a joint ask may enumerate (422 past it); ``workers`` / ``queue``: SPARQL queries
    answered at once and waiting (:mod:`.query_pool`; default: fitted to the cores, and four per worker)."""
    from linkkb import __version__

    from linkkb.app.service.ask_fast_path import AskFastPath
    from linkkb.app.service.http_options import OptionsAndCors

    from linkkb.app.service import (routes_ask, routes_console, routes_find, routes_meta, routes_models,
                                    routes_observations, routes_sparql, routes_store)

    service = Service(kb, reasoner, token, query_timeout=query_timeout, max_joint=max_joint)
    service.allow_updates = bool(allow_updates)
    service.allow_drop_all = bool(allow_drop_all)       # DROP ALL / CLEAR ALL (403 without it)
    workers = workers or default_workers()
    service.queries = QueryPool(workers, 4 * workers if queue is None else queue)

    async def lifespan(app: FastAPI):
        service.batcher = AskBatcher(service)
        service.batcher.start()
        yield
        await service.batcher.stop()
        service.queries.shutdown()

    app = FastAPI(title="linkkb", version=__version__,
                  description="A probabilistic knowledge base of instance-level n-ary knowledge for robots: "
                              "observations in, ranked answers out.", lifespan=lifespan)
    app.state.service = service
    app.add_middleware(routes_sparql.SparqlFastPath, service=service)   # innermost: inside the token check
    app.add_middleware(AskFastPath, service=service, handlers=app.exception_handlers)
    app.add_middleware(Guard, limit=max_body, token=token, metrics=service.metrics, hosts=hosts, access=AccessLog())
    app.add_middleware(OptionsAndCors, routes=lambda: app.routes, origins=cors)     # outside the token check
    _add_error_handlers(app)
    _declare_bearer(app)
    for module in (routes_meta, routes_observations, routes_ask, routes_find, routes_sparql, routes_store, routes_models):
        app.include_router(module.router)
    routes_console.install(app)                 # the console page at / and its read-only endpoints
    return app


def _declare_bearer(app: FastAPI) -> None:
    """The OpenAPI document declares the bearer token (every operation but ``/health`` needs it when
    the service runs with one)."""
    generate = app.openapi

    def openapi() -> dict:
        spec = generate()
        spec.setdefault("components", {}).setdefault("securitySchemes", {})["bearer"] = {
            "type": "http", "scheme": "bearer", "description": "the token the service was started with "
                                                              "(--token or LINKKB_SERVE_TOKEN)"}
        for path, operations in spec.get("paths", {}).items():
            for operation in operations.values():
                operation["security"] = [] if path == "/health" else [{"bearer": []}]
        return spec
    app.openapi = openapi                   # type: ignore[method-assign]


def serve(kb: Any, host: str = "127.0.0.1", port: int = 8000, reasoner: str | None = None, token: str | None = None,
          max_body: int = DEFAULT_MAX_BODY, log_level: str = "warning", allow_hosts: tuple[str, ...] = (),
          query_timeout: float = DEFAULT_QUERY_TIMEOUT, max_joint: int = DEFAULT_MAX_JOINT,
          allow_updates: bool = False, cors: tuple[str, ...] = (), announce: Any = None,
          workers: int | None = None, queue: int | None = None, allow_drop_all: bool = False) -> None:
    """Run the service with uvicorn until interrupted (one process: the KB lives in it). Requests
    must name ``host`` (on loopback: a loopback name) or one of ``allow_hosts`` in their Host header.
    The port is bound first (a port in use is a :class:`LinkKBError`), then ``announce(url)`` is
    called; while it serves, the KB's folder names this server as its owner (:mod:`linkkb.store.served`)."""
    from linkkb.app.service.listen import bind, run

    token = check_token(token if token is not None else os.environ.get(TOKEN_ENV))
    check_bind(host, token)
    if allow_updates and not token:
        raise LinkKBError("--allow-updates needs a token (--token TOKEN or LINKKB_SERVE_TOKEN): updates "
                          "change the robot's memory")
    sock = bind(host, port)
    app = create_app(kb, reasoner=reasoner, token=token, max_body=max_body, hosts=allowed_hosts(host, allow_hosts),
                     query_timeout=query_timeout, max_joint=max_joint, allow_updates=allow_updates, cors=cors,
                     workers=workers, queue=queue, allow_drop_all=allow_drop_all)
    folder = kb.path if kb.path is not None and kb.store.path is not None else None   # an on-disk store
    run(app, sock, host, log_level, folder, token, announce)


def default_workers() -> int:
    """SPARQL worker threads by default: one per core, at least 2 and at most 8."""
    return max(2, min(8, os.cpu_count() or 2))


def check_token(token: str | None) -> str | None:
    """The token as given (None: none), refusing a blank one: no client could send it."""
    if token is not None and not token.strip():
        raise LinkKBError("the token is blank (--token or LINKKB_SERVE_TOKEN): give a real one, or none "
                          "on loopback")
    if token is not None and token != token.strip():
        raise LinkKBError("the token starts or ends with whitespace, which clients cannot send in a header; "
                          "remove it")
    return token
