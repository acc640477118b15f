"""The service's pure ASGI middleware: payload limit, token, request metrics and the access log."""

from __future__ import annotations

import hmac
import json
import time
from typing import Any, Callable

from linkkb.app.service.metrics import Metrics

#: What needs no token: liveness, and the console and API pages and their static files (they hold no
#: data; the pages send the token the person gives them with every request they make).
PUBLIC = ("/health", "/", "/docs")
PUBLIC_PREFIX = "/console/static/"


class Guard:
    """413 over the payload limit (by Content-Length, or while streaming), 401 without the token,
    and request counts and latency for /metrics."""

    def __init__(self, app: Any, limit: int, token: str | None, metrics: Metrics,
                 hosts: frozenset[str] | None = None, access: Callable[[str, str, int, float], None] | None = None
                 ) -> None:
        self.app, self.limit, self.token, self.metrics, self.hosts = app, limit, token, metrics, hosts
        self.access = access        # called with method, path, status, seconds once a request is answered

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        t0 = time.perf_counter()
        path, status = scope["path"], [500]
        headers = dict(scope["headers"])

        async def reply(code: int, message: str) -> None:
            status[0] = code
            body = json.dumps({"error": message, "field": None}).encode()
            extra = [(b"www-authenticate", b"Bearer")] if code == 401 else []
            await send({"type": "http.response.start", "status": code,
                        "headers": [(b"content-type", b"application/json"),
                                    (b"content-length", str(len(body)).encode())] + extra})
            await send({"type": "http.response.body", "body": body})

        try:
            refusal = self._host_refusal(headers.get(b"host"))
            if refusal:
                return await reply(400, refusal)
            if self.token and path not in PUBLIC and not path.startswith(PUBLIC_PREFIX):
                given = headers.get(b"authorization", b"").decode("latin-1")
                if not (given.startswith("Bearer ") and hmac.compare_digest(given[7:].encode(), self.token.encode())):
                    return await reply(401, "missing or wrong token: send 'Authorization: Bearer TOKEN'")
            length = headers.get(b"content-length")
            if length is not None and length.isdigit() and int(length) > self.limit:
                return await reply(413, f"payload of {int(length)} bytes is over the limit of {self.limit} bytes")
            await self._limited(scope, receive, send, reply, status)
        finally:
            seconds = time.perf_counter() - t0
            self.metrics.request(path, status[0], seconds)
            if self.access is not None:
                self.access(scope["method"], path, status[0], seconds)

    def _host_refusal(self, given: bytes | None) -> str | None:
        """Why the ``Host`` header is refused (None when the server serves that name)."""
        if self.hosts is None:
            return None
        text = (given or b"").decode("latin-1").strip().lower()
        name = text[1:text.index("]")] if text.startswith("[") and "]" in text else text.rsplit(":", 1)[0]
        if name in self.hosts:
            return None
        shown = text[:60] + ("..." if len(text) > 60 else "")
        return (f"Host {shown!r} is not a name this server serves; use one of {', '.join(sorted(self.hosts))} "
                "(or start it with --allow-host NAME)")

    async def _limited(self, scope: dict, receive: Any, send: Any, reply: Any, status: list) -> None:
        """Run the app, counting the body as it streams; past the limit the app sees a disconnect and
        the client gets 413."""
        seen, over, replied = [0], [False], [False]

        async def limited_receive() -> dict:
            if over[0]:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                seen[0] += len(message.get("body", b""))
                if seen[0] > self.limit:
                    over[0] = True
                    return {"type": "http.disconnect"}
            return message

        async def tracking_send(message: dict) -> None:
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
