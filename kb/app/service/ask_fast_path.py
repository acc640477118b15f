"""``POST /ask`` past FastAPI's routing and dependency stack, for the common ask: one target, hard knowns.

FastAPI's routing, dependency solving and body handling cost about as much as answering a simple ask
with a model in memory. :class:`AskFastPath` reads the body itself and validates it with the very
model the route declares (:class:`~linkkb.app.service.schemas.AskRequest`). Only an ask that FastAPI
would have accepted and that the batcher answers (no ``command``, ``object``, ``at`` or ``write``; one
target; every known value hard) is answered here; every other request, a body the model refuses
included, goes on to FastAPI with the same bytes, so its answers and its 422s are FastAPI's own.
"""

from __future__ import annotations

import json
from typing import Any, Mapping

from pydantic import ValidationError
from starlette.requests import Request
from starlette.responses import JSONResponse

from linkkb.app.service.core import Service, refused
from linkkb.app.service.routes_ask import check_budget, distribution_json, query_of
from linkkb.app.service.schemas import AskRequest


def _json_body(scope: dict) -> bool:
    """Whether the request says its body is ``application/json`` (what FastAPI parses as JSON)."""
    for name, value in scope.get("headers", ()):
        if name == b"content-type":
            return value.split(b";", 1)[0].strip().lower() == b"application/json"
    return False


async def _read(receive: Any) -> tuple[list[dict], bytes | None]:
    """The request's messages as received, and its body (None when the client went away first)."""
    messages, chunks = [], []
    while True:
        message = await receive()
        messages.append(message)
        if message["type"] != "http.request":
            return messages, None
        chunks.append(message.get("body", b""))
        if not message.get("more_body", False):
            return messages, b"".join(chunks)


def _simple(body: AskRequest) -> bool:
    """An ask the batcher answers directly: no command, object memory or write; the query's shape
    (one target, hard knowns) is checked once it is a query."""
    return body.command is None and body.object is None and body.at is None and not body.write


class AskFastPath:
    """Pure ASGI middleware, innermost like ``routes_sparql.SparqlFastPath`` (inside the token, payload
    and CORS middleware). ``handlers``: the app's exception handlers, so that an error raised while
    answering gets the same JSON body as on the FastAPI route."""

    def __init__(self, app: Any, service: Service, handlers: Mapping) -> None:
        self.app, self.service, self.handlers = app, service, handlers

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["path"] != "/ask" or scope["method"] != "POST" or not _json_body(scope):
            return await self.app(scope, receive, send)
        messages, raw = await _read(receive)
        answer = self._answer(raw) if raw is not None else None
        if answer is not None:
            try:
                response = JSONResponse(await answer)
            except Exception as e:  # noqa: BLE001 - answered by the app's own handler, or raised on
                response = await self._handled(scope, e)
            return await response(scope, receive, send)
        replay = iter(messages)

        async def again() -> dict:
            return next(replay, None) or await receive()
        return await self.app(scope, again, send)

    def _answer(self, raw: bytes) -> Any:
        """The coroutine answering ``raw`` here, or None when FastAPI should have the request."""
        try:
            body = AskRequest.model_validate(json.loads(raw))
        except (ValueError, ValidationError, RecursionError):
            return None
        if not _simple(body):
            return None
        try:
            query = query_of(body.known, body.target)
        except Exception:   # noqa: BLE001 - the route raises the same error and answers it
            return None
        if len(query.targets) != 1 or any(not isinstance(v, str) for _, v in query.known):
            return None
        return self._ask(query, body)

    async def _ask(self, query: Any, body: AskRequest) -> dict:
        service = self.service
        name = body.reasoner or service.default_reasoner()
        check_budget(service, query)
        with refused(422, "known"):
            d = await service.batcher.ask(query, name, body.top_k)
        return distribution_json(d)

    async def _handled(self, scope: dict, error: Exception) -> Any:
        for cls in type(error).__mro__:
            handler = self.handlers.get(cls)
            if handler is not None:
                return await handler(Request(scope), error)
        raise error
