"""``OPTIONS``, ``Allow`` and CORS for every route of the service (pure ASGI middleware).

- ``OPTIONS PATH`` answers 204 with ``Allow`` listing every method some route serves at PATH
  (GET, POST, ...; OPTIONS itself), 404 for a path no route serves. It needs no token,
  so browsers can ask before they send one.
- ``HEAD PATH`` is answered for every path with a GET route: the GET answer's status and headers
  (``Content-Length`` included), without its body.
- A 405 answer gets the same complete ``Allow`` (Starlette names only the first route that matched
  the path, so ``GET`` and ``POST`` routes of one path hid each other).
- CORS is off by default: no ``Access-Control-*`` header is ever sent. ``linkkb serve --cors ORIGIN``
  (repeatable; ``*`` for any) allows browser clients of those origins: preflight requests get
  ``Access-Control-Allow-Origin/-Methods/-Headers``, every answer to such an origin gets
  ``Access-Control-Allow-Origin`` and ``Vary: Origin``.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

ALLOW_HEADERS = "Accept, Authorization, Content-Type, Idempotency-Key"


def flat_routes(routes: Iterable[Any]) -> Iterable[Any]:
    """Every route, with the routes of included routers (FastAPI keeps an included router as one
    entry whose ``original_router`` holds its routes)."""
    for route in routes:
        inner = getattr(route, "original_router", None)
        if inner is not None:
            yield from flat_routes(inner.routes)
        else:
            yield route


def allowed_methods(routes: Iterable[Any], path: str) -> list[str]:
    """Every method that a route serving ``path`` takes (and OPTIONS), or [] when no route serves
    the path."""
    methods: set[str] = set()
    for route in flat_routes(routes):
        regex = getattr(route, "path_regex", None)
        if regex is not None and regex.match(path) and getattr(route, "methods", None):
            methods |= set(route.methods)
    if not methods:
        return []
    methods.add("OPTIONS")
    if "GET" in methods:
        methods.add("HEAD")                 # answered by OptionsAndCors from the GET route
    order = ["GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"]
    return sorted(methods, key=lambda m: order.index(m) if m in order else len(order))


class OptionsAndCors:
    """ASGI middleware: OPTIONS, a complete Allow on 405, and CORS for ``origins`` (see the module)."""

    def __init__(self, app: Any, routes: Callable[[], Sequence[Any]], origins: Sequence[str] = ()) -> None:
        self.app, self.routes, self.origins = app, routes, tuple(origins)

    def _origin(self, headers: dict) -> str | None:
        origin = headers.get(b"origin", b"").decode("latin-1")
        if origin and ("*" in self.origins or origin in self.origins):
            return origin
        return None

    async def __call__(self, scope: dict, receive: Callable, send: Callable) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope["headers"]) if self.origins or scope["method"] == "OPTIONS" else {}
        origin = self._origin(headers)
        method = scope["method"]
        # what the routes allow at the path: only OPTIONS, HEAD and a 405 need it
        allow = allowed_methods(self.routes(), scope["path"]) if method in ("OPTIONS", "HEAD") else None
        if method == "OPTIONS":
            extra = [(b"allow", ", ".join(allow).encode())] if allow else []
            if origin is not None and allow:
                asked = headers.get(b"access-control-request-headers", b"").decode("latin-1")
                extra += [(b"access-control-allow-methods", ", ".join(allow).encode()),
                          (b"access-control-allow-headers", (asked or ALLOW_HEADERS).encode("latin-1")),
                          (b"access-control-max-age", b"600")]
            extra += self._cors(origin)
            await send({"type": "http.response.start", "status": 204 if allow else 404,
                        "headers": extra + [(b"content-length", b"0")]})
            return await send({"type": "http.response.body", "body": b""})

        head = method == "HEAD" and "GET" in (allow or ())
        if head:                            # HEAD: the GET answer's status and headers, no body
            scope = {**scope, "method": "GET"}

        async def patched(message: dict) -> None:
            if head and message["type"] == "http.response.body":
                if message.get("more_body", False):
                    return
                message = {"type": "http.response.body", "body": b"", "more_body": False}
            if message["type"] == "http.response.start" and (message["status"] == 405 or origin is not None):
                out = [(k, v) for k, v in message.get("headers", [])
                       if not (message["status"] == 405 and k.lower() == b"allow")]
                allowed = allowed_methods(self.routes(), scope["path"]) if message["status"] == 405 else []
                if allowed:
                    out.append((b"allow", ", ".join(allowed).encode()))
                message = {**message, "headers": out + self._cors(origin)}
            await send(message)

        await self.app(scope, receive, patched)

    def _cors(self, origin: str | None) -> list[tuple[bytes, bytes]]:
        if origin is None:
            return []
        value = b"*" if self.origins == ("*",) else origin.encode("latin-1")
        return [(b"access-control-allow-origin", value), (b"vary", b"Origin"),
                (b"access-control-expose-headers", b"Content-Type, Allow")]
