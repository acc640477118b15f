"""The KB as an HTTP service for planners in any language (FastAPI on uvicorn; ``linkkb serve``).

Endpoints (the OpenAPI document is at ``/openapi.json``, browsable at ``/docs``):

==========================  =========================================================================
``GET  /health``            liveness (never needs the token)
``GET  /metrics``           Prometheus text: requests, latency, asks, ask batch sizes, observations
``POST /observations``      add observations (one transaction per request)
``GET  /observations``      stored observations (``object_id``, ``latest``, ``limit``, ``offset``)
``POST /ask``               a query: ``known`` + ``target`` (or an English ``command``) -> distribution
``POST /search``            object search: ranked (room, location) pairs for a description
``GET|POST /sparql``        SPARQL 1.1 protocol (``sparql_protocol``); updates need --allow-updates + token
``GET  /reasoners``         registered reasoners
``POST /train``             train a reasoner on the KB (stored in the KB folder when there is one)
``POST /reload``            load a reasoner's model from a model folder / the KB folder
==========================  =========================================================================

Concurrency: uvicorn runs one event loop; KB calls run in worker threads. Writes (observe, train's
swap, reload, SPARQL update) take one lock, so each request is one store transaction and no two
interleave; reads run beside them (Oxigraph reads see a consistent snapshot; the rdflib store is not
thread-safe, so there reads take the lock too). Concurrent asks are **micro-batched**: while one batch
is being answered, new asks queue, and the next batch answers them all with one ``ask_many`` (one
``predict`` per chain step), so a single client waits for nobody and many clients share the work.

Security: with a token (``--token`` / ``LINKKB_SERVE_TOKEN``) every endpoint except ``/health`` needs
``Authorization: Bearer TOKEN`` (401 otherwise); binding to anything but loopback requires one. A
SPARQL update needs ``--allow-updates`` and the token, even on loopback. CORS is off unless
``--cors ORIGIN`` (``http_options``). Bodies over ``max_body`` bytes get 413; malformed
bodies 422 with JSON naming the field (``{"error": "...", "field": "observations.0.properties"}``).
"""

from __future__ import annotations

import asyncio
import hmac
import json
import os
import threading
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Optional

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, PlainTextResponse

from linkkb.ontology import LinkKBError, Query, QueryError
from linkkb.store import StoreError

from .service_schemas import (AskRequest, AskResponse, Health, ObservationList, ObserveRequest, ObserveResponse,
                              ReasonerOut, ReloadRequest, ReloadResponse, SearchRequest, SearchResponse,
                              TrainRequest, TrainResponse)

TOKEN_ENV = "LINKKB_SERVE_TOKEN"
DEFAULT_MAX_BODY = 8 << 20
LOOPBACK = ("127.0.0.1", "localhost", "::1")
MAX_BATCH = 512


class ServiceError(Exception):
    """An error answered as JSON ``{"error": message, "field": field}`` with an HTTP status."""

    def __init__(self, status: int, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.status, self.message, self.field = status, message, field


def check_bind(host: str, token: str | None) -> None:
    """Refuse to serve beyond loopback without a token."""
    if host not in LOOPBACK and not token:
        raise LinkKBError(f"binding to {host} (not loopback) needs a token: --token TOKEN or {TOKEN_ENV}=TOKEN")


# ---- ASGI middleware: payload limit, token, metrics ------------------------------------------------
class _Guard:
    """Pure ASGI middleware: 413 over the payload limit (by Content-Length, or while streaming),
    401 without the token, and request counts and latency for /metrics."""

    def __init__(self, app, limit: int, token: str | None, metrics: "Metrics") -> None:
        self.app, self.limit, self.token, self.metrics = app, limit, token, metrics

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        t0 = time.perf_counter()
        path, status = scope["path"], [500]
        headers = dict(scope["headers"])

        async def reply(code: int, message: str) -> None:
            status[0] = code
            body = json.dumps({"error": message}).encode()
            extra = [(b"www-authenticate", b"Bearer")] if code == 401 else []
            await send({"type": "http.response.start", "status": code,
                        "headers": [(b"content-type", b"application/json"),
                                    (b"content-length", str(len(body)).encode())] + extra})
            await send({"type": "http.response.body", "body": body})

        try:
            if self.token and path != "/health":
                given = headers.get(b"authorization", b"").decode("latin-1")
                if not (given.startswith("Bearer ") and hmac.compare_digest(given[7:].encode(), self.token.encode())):
                    return await reply(401, "missing or wrong token: send 'Authorization: Bearer TOKEN'")
            length = headers.get(b"content-length")
            if length is not None and length.isdigit() and int(length) > self.limit:
                return await reply(413, f"payload of {int(length)} bytes is over the limit of {self.limit} bytes")
            seen, over, replied = [0], [False], [False]

            async def limited_receive():
                if over[0]:
                    return {"type": "http.disconnect"}
                message = await receive()
                if message["type"] == "http.request":
                    seen[0] += len(message.get("body", b""))
                    if seen[0] > self.limit:       # the app sees a disconnect; the client gets 413
                        over[0] = True
                        return {"type": "http.disconnect"}
                return message

            async def tracking_send(message):
                if over[0]:
                    if not replied[0]:
                        replied[0] = True
                        await reply(413, f"payload is over the limit of {self.limit} bytes")
                    return
                if message["type"] == "http.response.start":
                    status[0] = message["status"]
                await send(message)

            try:
                await self.app(scope, limited_receive, tracking_send)
            except Exception:
                if not over[0]:
                    raise
            if over[0] and not replied[0]:
                replied[0] = True
                await reply(413, f"payload is over the limit of {self.limit} bytes")
        finally:
            self.metrics.request(path, status[0], time.perf_counter() - t0)


class Metrics:
    """Counters for ``/metrics`` (Prometheus text exposition format)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.requests: dict[tuple[str, int], int] = defaultdict(int)
        self.seconds: dict[str, float] = defaultdict(float)
        self.asks = self.batches = 0
        self.started = time.time()

    def request(self, path: str, status: int, seconds: float) -> None:
        known = path if path in _ROUTES else "other"
        with self.lock:
            self.requests[(known, status)] += 1
            self.seconds[known] += seconds

    def batch(self, size: int) -> None:
        with self.lock:
            self.asks += size
            self.batches += 1

    def text(self, observations: int) -> str:
        lines = ["# HELP linkkb_requests_total HTTP requests by path and status.",
                 "# TYPE linkkb_requests_total counter"]
        with self.lock:
            for (path, status), n in sorted(self.requests.items()):
                lines.append(f'linkkb_requests_total{{path="{path}",status="{status}"}} {n}')
            lines += ["# HELP linkkb_request_seconds_total Time spent answering, by path.",
                      "# TYPE linkkb_request_seconds_total counter"]
            for path, s in sorted(self.seconds.items()):
                lines.append(f'linkkb_request_seconds_total{{path="{path}"}} {s:.6f}')
            lines += ["# HELP linkkb_asks_total Queries answered by /ask.", "# TYPE linkkb_asks_total counter",
                      f"linkkb_asks_total {self.asks}",
                      "# HELP linkkb_ask_batches_total Batched predict rounds (asks / batches = mean batch size).",
                      "# TYPE linkkb_ask_batches_total counter", f"linkkb_ask_batches_total {self.batches}"]
        lines += ["# HELP linkkb_observations Observations in the KB.", "# TYPE linkkb_observations gauge",
                  f"linkkb_observations {observations}",
                  "# HELP linkkb_uptime_seconds Seconds since the service started.",
                  "# TYPE linkkb_uptime_seconds gauge", f"linkkb_uptime_seconds {time.time() - self.started:.1f}"]
        return "\n".join(lines) + "\n"


_ROUTES = {"/health", "/metrics", "/observations", "/ask", "/search", "/sparql", "/reasoners", "/train",
           "/reload", "/openapi.json", "/docs"}


# ---- micro-batching of asks -------------------------------------------------------------------------
class AskBatcher:
    """Answers concurrent asks together: whatever queued while the previous batch ran goes into one
    ``kb.ask_many`` per (reasoner, top_k). One client never waits for a timer."""

    def __init__(self, service: "Service") -> None:
        self.service = service
        self.queue: asyncio.Queue = asyncio.Queue()
        self.task: asyncio.Task | None = None

    def start(self) -> None:
        self.task = asyncio.get_running_loop().create_task(self._run())

    async def stop(self) -> None:
        if self.task is not None:
            self.task.cancel()
            try:
                await self.task
            except asyncio.CancelledError:
                pass

    async def ask(self, query: Query, reasoner: str, top_k: int | None):
        future = asyncio.get_running_loop().create_future()
        await self.queue.put((query, reasoner, top_k, future))
        return await future

    async def _run(self) -> None:
        from starlette.concurrency import run_in_threadpool

        while True:
            items = [await self.queue.get()]
            while not self.queue.empty() and len(items) < MAX_BATCH:
                items.append(self.queue.get_nowait())
            groups: dict[tuple, list] = defaultdict(list)
            for item in items:
                groups[(item[1], item[2])].append(item)
            for (reasoner, top_k), group in groups.items():
                try:
                    qs = [g[0] for g in group]
                    results = await run_in_threadpool(self.service.answer_batch, qs, reasoner, top_k)
                except BaseException as e:  # noqa: BLE001 - every waiting request gets the error
                    results = [e] * len(group)
                for (_, _, _, future), result in zip(group, results):
                    if future.done():
                        continue
                    if isinstance(result, BaseException):
                        future.set_exception(result)
                    else:
                        future.set_result(result)
                self.service.metrics.batch(len(group))


# ---- the service ------------------------------------------------------------------------------------
class Service:
    """One KB behind the endpoints; holds the write lock, the batcher and the metrics."""

    def __init__(self, kb, reasoner: str = "link-ar", token: str | None = None) -> None:
        self.kb, self.reasoner, self.token = kb, reasoner, token
        self.write_lock = threading.RLock()
        # Oxigraph gives readers a consistent snapshot; rdflib's store is not thread-safe
        self.read_lock = self.write_lock if kb.store.kind == "memory" else _NoLock()
        self.metrics = Metrics()
        self.batcher: AskBatcher | None = None
        self._parser = None

    def answer_batch(self, queries: list[Query], reasoner: str, top_k: int | None) -> list:
        """Answers for a batch; if the batch fails, each query alone, so one bad query fails only itself."""
        with self.read_lock:
            try:
                return self.kb.ask_many(queries, reasoner=reasoner, top_k=top_k)
            except LinkKBError:
                if len(queries) == 1:
                    raise
            out: list = []
            for q in queries:
                try:
                    out.append(self.kb.ask_many([q], reasoner=reasoner, top_k=top_k)[0])
                except LinkKBError as e:
                    out.append(e)
            return out

    def parse_command(self, text: str) -> tuple[Query, dict]:
        try:
            from linkkb.adapters.language import CommandParser
        except ImportError:
            raise ServiceError(422, "natural-language commands need the language adapter "
                                    "(linkkb.adapters.language), which this installation lacks; "
                                    "send known and target instead", "command") from None
        if self._parser is None:
            self._parser = CommandParser(self.kb.schema)
        parse = self._parser.parse(text)
        try:
            return parse.query(self.kb.schema), parse.as_dict()
        except LinkKBError as e:
            raise ServiceError(422, str(e), "command") from None


class _NoLock:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def _query_of(known: Any, target: Any) -> Query:
    if target is None or target == [] or target == "":
        raise ServiceError(422, "a query needs a target role (target: \"location\" or [\"room\", \"location\"])",
                           "target")
    try:
        return Query.make(known if known is not None else {}, target)
    except LinkKBError as e:
        raise ServiceError(422, str(e), "known") from None


def _distribution_json(d) -> dict:
    values = [list(v) if isinstance(v, tuple) else v for v in d.values]
    return {"roles": list(d.roles), "values": values, "probabilities": [float(p) for p in d.probs],
            "reasoner": d.reasoner}


def _field_of(error: LinkKBError, default: str) -> str:
    name = type(error).__name__
    if name == "UnknownRoleError":
        return default if default != "known" else "known (role)"
    if name == "ReasonerError" and "reasoner" in str(error).lower():
        return "reasoner"
    return default


@contextmanager
def _refused(status: int, field: str, errors: tuple = (LinkKBError,), prefix: str = ""):
    """Inside the block, one of ``errors`` (the KB's own clear errors) becomes an HTTP ``status``
    naming ``field`` (refined by :func:`_field_of`); a StoreError passes to its own handler (the
    store failed, not the request)."""
    try:
        yield
    except StoreError:
        raise
    except errors as e:
        raise ServiceError(status, prefix + str(e), _field_of(e, field) if isinstance(e, LinkKBError) else field
                           ) from None


def create_app(kb, reasoner: str = "link-ar", token: str | None = None, max_body: int = DEFAULT_MAX_BODY,
               allow_updates: bool = False, cors: tuple[str, ...] = ()) -> FastAPI:
    """The FastAPI app serving ``kb``. ``token``: required on every endpoint but /health when set.
    ``allow_updates``: accept SPARQL updates (with the token); ``cors``: browser origins allowed."""
    from .http_options import OptionsAndCors

    service = Service(kb, reasoner, token)
    service.allow_updates = bool(allow_updates)

    async def lifespan(app):
        service.batcher = AskBatcher(service)
        service.batcher.start()
        yield
        await service.batcher.stop()

    app = FastAPI(title="linkkb", version=_version(),
                  description="A probabilistic knowledge base of instance-level n-ary knowledge for robots: "
                              "observations in, ranked answers out.", lifespan=lifespan)
    app.state.service = service
    app.add_middleware(_Guard, limit=max_body, token=token, metrics=service.metrics)
    app.add_middleware(OptionsAndCors, routes=lambda: app.routes, origins=cors)     # outside the token check

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, exc: RequestValidationError):
        errors = exc.errors()
        first = errors[0] if errors else {}
        loc = [str(x) for x in first.get("loc", ()) if x != "body"]
        field = ".".join(loc) or "body"
        message = f"{field}: {first.get('msg', 'invalid')}"
        return JSONResponse(status_code=422, content={"error": message, "field": field,
                                                      "detail": json.loads(json.dumps(errors, default=str))})

    @app.exception_handler(ServiceError)
    async def _service_error(request: Request, exc: ServiceError):
        return JSONResponse(status_code=exc.status, content={"error": exc.message, "field": exc.field})

    @app.exception_handler(StoreError)
    async def _store_error(request: Request, exc: StoreError):
        return JSONResponse(status_code=503, content={"error": str(exc), "field": None})

    @app.exception_handler(LinkKBError)
    async def _kb_error(request: Request, exc: LinkKBError):
        return JSONResponse(status_code=422, content={"error": str(exc), "field": None})

    # ---- health, metrics, reasoners -----------------------------------------------------------------
    @app.get("/health", response_model=Health)
    def health():
        return {"status": "ok", "store": kb.store.kind, "schema": kb.schema.name, "reasoner": service.reasoner}

    @app.get("/metrics", response_class=PlainTextResponse)
    def metrics():
        with service.read_lock:
            n = len(kb)
        return PlainTextResponse(service.metrics.text(n), media_type="text/plain; version=0.0.4")

    @app.get("/reasoners", response_model=list[ReasonerOut])
    def reasoners():
        from linkkb.reasoners.registry import available

        stored = set(kb.stored_models()) if hasattr(kb, "stored_models") else set()
        return [{"name": i.name, "version": i.version, "package": i.package, "description": i.description,
                 "stored": i.name in stored} for i in available()]

    # ---- observations --------------------------------------------------------------------------------
    @app.post("/observations", response_model=ObserveResponse, status_code=201)
    def observe(body: ObserveRequest):
        items = []
        for o in body.observations:
            props = o.properties
            pairs = ([(r, v) for r, vs in props.items() for v in ([vs] if isinstance(vs, str) else vs)]
                     if isinstance(props, dict) else [tuple(p) for p in props])
            items.append({"properties": pairs, "object_id": o.object_id, "instance_id": o.instance_id,
                          "time": o.time, "source": o.source, "iri": o.iri})
        from linkkb.ontology import Observation

        obs = [Observation.make(x["properties"], x["object_id"], x["instance_id"], x["time"], x["source"], x["iri"])
               for x in items]
        with _refused(422, "observations"), service.write_lock:
            iris = kb.observe(obs)
        return JSONResponse(status_code=201, content={"added": len(iris), "iris": iris})

    @app.get("/observations", response_model=ObservationList)
    def list_observations(object_id: Optional[str] = None, latest: bool = False, limit: Optional[int] = None,
                          offset: int = 0):
        with service.read_lock:
            obs = kb.observations(object_id, latest=latest)
        page = obs[offset:offset + limit] if limit is not None else obs[offset:]
        return JSONResponse({"total": len(obs), "observations": [
            {"iri": o.iri, "object_id": o.object_id, "instance_id": o.instance_id, "time": o.time,
             "source": o.source, "properties": [list(p) for p in o.pairs]} for o in page]})

    # ---- asking ---------------------------------------------------------------------------------------
    @app.post("/ask", response_model=AskResponse)
    async def ask(body: AskRequest):
        parsed = None
        if body.command is not None:
            if body.known is not None or body.target is not None:
                raise ServiceError(422, "give either command or known/target, not both", "command")
            query, parsed = service.parse_command(body.command)
        else:
            query = _query_of(body.known, body.target)
        name = body.reasoner or service.reasoner
        if body.write:
            if not body.about:
                raise ServiceError(422, "write=true needs about: the observation IRI the predictions are about",
                                   "about")
            from starlette.concurrency import run_in_threadpool

            def write():
                with service.write_lock:
                    before = {p["iri"] for p in kb.predictions(body.about)}
                    d = kb.ask(query, reasoner=name, top_k=body.top_k, write=True, about=body.about)
                    return d, [p["iri"] for p in kb.predictions(body.about) if p["iri"] not in before]
            with _refused(422, "about"):
                d, written = await run_in_threadpool(write)
            return JSONResponse({**_distribution_json(d), "predictions": written, "parsed": parsed})
        with _refused(422, "command" if parsed is not None else "known"):
            d = await service.batcher.ask(query, name, body.top_k)
        out = _distribution_json(d)
        if parsed is not None:
            out["parsed"] = parsed
        return JSONResponse(out)

    @app.post("/search", response_model=SearchResponse)
    def search(body: SearchRequest):
        name = body.reasoner or service.reasoner
        with _refused(422, "known"), service.read_lock:
            if hasattr(kb, "search"):
                r = kb.search(body.known, reasoner=name, top_k=body.top_k)
                hits = [{"room": h.room, "location": h.location, "probability": float(h.probability)}
                        for h in r.hits]
                return JSONResponse({"hits": hits, "mode": r.mode, "reasoner": r.reasoner})
            d = kb.ask(Query.make(body.known, ["room", "location"]), reasoner=name, top_k=body.top_k)
        hits = [{"room": v[0], "location": v[1], "probability": float(p)} for v, p in zip(d.values, d.probs)]
        return JSONResponse({"hits": hits, "mode": "joint", "reasoner": d.reasoner})

    # ---- SPARQL 1.1 protocol (linkkb.app.sparql_protocol) ----------------------------------------------
    @app.api_route("/sparql", methods=["GET", "POST"])
    async def sparql(request: Request):
        from .sparql_protocol import handle

        return await handle(request, service)

    # ---- models -------------------------------------------------------------------------------------------
    @app.post("/train", response_model=TrainResponse)
    def train(body: TrainRequest):
        name = body.reasoner or service.reasoner
        t0 = time.perf_counter()
        try:
            with _refused(422, "config"):
                model = kb.train(name, seed=body.seed, **body.config)      # trains on a snapshot; swaps at the end
        except TypeError as e:
            raise ServiceError(422, f"bad reasoner config: {e}", "config") from None
        seconds = time.perf_counter() - t0
        saved = None
        if kb.path is not None:
            target = _model_dir(kb, name)
            if not (target / "config.json").exists():       # the KB saves its own models where it can
                with service.write_lock:
                    model.save(target)
            saved = str(target)
        n = int(model.fit_info.get("train_rows", 0)) if hasattr(model, "fit_info") else 0
        return JSONResponse({"reasoner": name, "observations": n or len(kb), "seconds": round(seconds, 3),
                             "saved": saved})

    @app.post("/reload", response_model=ReloadResponse)
    def reload(body: ReloadRequest):
        name = body.reasoner or service.reasoner
        folder = Path(body.model_dir) if body.model_dir else (_model_dir(kb, name) if kb.path is not None else None)
        if folder is None or not (folder / "config.json").exists():
            raise ServiceError(404, f"no stored model of {name!r}" + (f" at {folder}" if folder else
                               " (this KB has no folder; give model_dir)"), "model_dir")
        try:
            with service.write_lock:
                model = kb.use(folder, reasoner=body.reasoner)
        except LinkKBError as e:
            raise ServiceError(422, str(e), "model_dir") from None
        return JSONResponse({"reasoner": model.name, "model_dir": str(folder)})

    return app


def _model_dir(kb, name: str) -> Path:
    return Path(kb.path) / "models" / name


def _version() -> str:
    from linkkb import __version__

    return __version__


def serve(kb, host: str = "127.0.0.1", port: int = 8000, reasoner: str = "link-ar", token: str | None = None,
          max_body: int = DEFAULT_MAX_BODY, log_level: str = "warning", allow_updates: bool = False,
          cors: tuple[str, ...] = ()) -> None:
    """Run the service with uvicorn until interrupted (one process: the KB lives in it)."""
    import uvicorn

    token = token or os.environ.get(TOKEN_ENV) or None
    check_bind(host, token)
    if allow_updates and not token:
        raise LinkKBError("--allow-updates needs a token (--token TOKEN or LINKKB_SERVE_TOKEN): updates "
                          "change the robot's memory")
    app = create_app(kb, reasoner=reasoner, token=token, max_body=max_body, allow_updates=allow_updates, cors=cors)
    uvicorn.run(app, host=host, port=port, log_level=log_level, access_log=False)
