"""What every router of the service shares: the :class:`Service` (one KB, its locks, the ask
batcher, the metrics), :class:`ServiceError` and the mapping of the KB's errors to HTTP statuses."""

from __future__ import annotations

import threading
from collections import OrderedDict
from contextlib import contextmanager
from typing import Any, Iterator

from fastapi import Request

from linkkb.ontology import LinkKBError, Query
from linkkb.reasoners.contract import ReasonerFailure
from linkkb.store.base import StoreError

from linkkb.app.service.metrics import Metrics

TOKEN_ENV = "LINKKB_SERVE_TOKEN"
DEFAULT_MAX_BODY = 8 << 20
DEFAULT_QUERY_TIMEOUT = 30.0
DEFAULT_MAX_JOINT = 100_000
LOOPBACK = ("127.0.0.1", "localhost", "::1")


class ServiceError(Exception):
    """An error answered as JSON ``{"error": message, "field": field}`` with an HTTP status."""

    def __init__(self, status: int, message: str, field: str | None = None,
                 headers: dict[str, str] | None = None) -> None:
        super().__init__(status, message, field, headers)   # args re-create it (a worker process pickles it)
        self.status, self.message, self.field, self.headers = status, message, field, dict(headers or {})

    def __str__(self) -> str:
        return self.message


class _NoLock:
    """A lock that is not one: readers of a store that gives consistent snapshots take this."""

    def __enter__(self) -> "_NoLock":
        return self

    def __exit__(self, *exc: object) -> bool:
        return False


class Service:
    """One KB behind the endpoints; holds the write lock, the batcher, the metrics and the limits."""

    def __init__(self, kb: Any, reasoner: str | None = None, token: str | None = None,
                 query_timeout: float = DEFAULT_QUERY_TIMEOUT, max_joint: int = DEFAULT_MAX_JOINT) -> None:
        self.kb, self.reasoner, self.token = kb, reasoner, token
        self.query_timeout, self.max_joint = query_timeout, max_joint
        self.allow_updates = False                    # SPARQL updates (linkkb serve --allow-updates)
        self.allow_drop_all = False                   # DROP ALL / CLEAR ALL among them (--allow-drop-all)
        self.write_lock = threading.RLock()
        # Oxigraph gives readers a consistent snapshot; rdflib's store is not thread-safe
        self.read_lock = _NoLock() if kb.store.capabilities.snapshot_reads else self.write_lock
        self.metrics = Metrics()
        self.batcher: Any = None                      # an AskBatcher, started with the app
        self.queries: Any = None                      # the SPARQL QueryPool (create_app)
        self.joint_slots = threading.BoundedSemaphore(2)     # joint asks answered in worker processes at once
        # a store whose engine runs here can be queried in a forked worker; a remote endpoint's client
        # holds sockets a child must not share, and killing a child would not stop the remote query
        self.forks = kb.store.capabilities.in_process
        self.idempotency_keys: OrderedDict[str, str] = OrderedDict()   # Idempotency-Key -> batch digest
        self._parser: Any = None

    def default_reasoner(self) -> str:
        """The reasoner of a request that names none: ``--reasoner`` if the server was given one, else
        the KB's default (its most recently trained model, else cooccur: never a long training inside
        a request)."""
        return self.reasoner or self.kb.default_reasoner()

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
        """An English command as a query and how it was read; 422 naming ``command`` if it is not understood."""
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


async def get_service(request: Request) -> Service:
    """The app's :class:`Service` (a FastAPI dependency of every router; async, so that FastAPI
    calls it on the event loop instead of sending each request through a worker thread for it)."""
    return request.app.state.service


def field_of(error: LinkKBError, default: str) -> str:
    """The request field a KB error is about, where its type tells more than ``default``."""
    name = type(error).__name__
    if name == "UnknownRoleError":
        return default if default != "known" else "known (role)"
    if name == "ReasonerError" and "reasoner" in str(error).lower():
        return "reasoner"
    return default


@contextmanager
def refused(status: int, field: str, errors: tuple = (LinkKBError,), prefix: str = "") -> Iterator[None]:
    """Inside the block, one of ``errors`` (the KB's own clear errors) becomes an HTTP ``status``
    naming ``field`` (refined by :func:`field_of`); a StoreError or a ReasonerFailure passes to its
    own handler (the store or the reasoner failed, not the request)."""
    try:
        yield
    except (StoreError, ReasonerFailure):
        raise
    except errors as e:
        raise ServiceError(status, prefix + str(e), field_of(e, field) if isinstance(e, LinkKBError) else field
                           ) from None


_WHY = {400: "a malformed request: a bad parameter, a SPARQL syntax error, a Host this server does not serve",
        401: "the token is missing or wrong (a server started with --token)",
        403: "not allowed: a SPARQL update or a /store write on a server without --allow-updates and a token, a "
             "KB graph only the KB writes, a model outside the KB's models/ folder",
        404: "no such model, or no such graph (/store)",
        406: "none of the media types in Accept can be produced",
        409: "the reasoner asked for is not trained for this KB (the error gives the command that trains it)",
        413: "the request body is over the server's --max-body",
        415: "the request body's Content-Type is not one this endpoint reads",
        422: "the request is well formed but wrong: a misspelt field or value (the error names the nearest "
             "valid choice), a joint query over the budget of value combinations",
        500: "the reasoner failed: its fit raised, or its answer broke the predict contract (the error names it)",
        503: "the store failed, or the work ran past the server's time limit and was stopped"}


def errors(*codes: int, by_reference: bool = False) -> dict:
    """OpenAPI ``responses`` for the error statuses a route answers, each with the :class:`ErrorOut`
    body as JSON. ``by_reference``: for a route whose own media type is not JSON (FastAPI would file
    the error body under that type); some other route must name the model, so it is in the schemas."""
    from linkkb.app.service.schemas import ErrorOut

    if by_reference:
        body = {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorOut"}}}
        return {code: {"description": _WHY[code], "content": body} for code in codes}
    return {code: {"model": ErrorOut, "description": _WHY[code]} for code in codes}


def allowed_hosts(host: str, extra: tuple[str, ...] = ()) -> frozenset[str] | None:
    """The names a request's ``Host`` may give for a server bound to ``host`` (None: any). On loopback
    only loopback names, so a web page that rebinds its DNS name to 127.0.0.1 cannot reach the KB."""
    if host in LOOPBACK or host.startswith("127."):
        return frozenset(LOOPBACK) | {host} | set(extra)
    if host in ("0.0.0.0", "::", "") and not extra:
        return None
    return frozenset({host, *extra})
