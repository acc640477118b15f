"""A real HTTP server on loopback that misbehaves as a broken or hostile SPARQL endpoint would.

The first path segment picks the behaviour, for every request under it (query, update, graph
store): ``http://127.0.0.1:PORT/<mode>/query``. The modes:

- ``endless``: 200 ``application/sparql-results+json`` whose bindings never end;
- ``endless-nt``: 200 ``application/n-triples`` that never ends;
- ``html``: 200 ``text/html`` (a login page, a proxy's error page);
- ``wrong-variable``: 200 SPARQL JSON with the variable ``?x`` whatever was asked, one row;
- ``no-rows``: 200 SPARQL JSON with the variable ``?n`` and no row;
- ``redirect``: 302 to itself, for ever;
- ``bad-xml``: 200 ``application/sparql-results+xml`` that is not XML;
- ``truncated``: 200 SPARQL JSON whose body stops before its Content-Length;
- ``silent``: accepts the request and never answers;
- ``many-rows``: a valid SPARQL JSON answer of 5,000 rows of ``?n`` (not a failure: for row caps).

This is a real socket server (``http.server``), not a mock: the client's HTTP stack, timeouts and
limits all run as they would against a real endpoint.
"""

from __future__ import annotations

import contextlib
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Iterator

JSON = "application/sparql-results+json"
_ROW = b'{"n":{"type":"literal","value":"1","datatype":"http://www.w3.org/2001/XMLSchema#integer"}},'
_TRIPLE = b'<http://example.org/s> <http://example.org/p> "an endless graph" .\n'
MODES = ("endless", "endless-nt", "html", "wrong-variable", "no-rows", "redirect", "bad-xml", "truncated",
         "silent")


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: object) -> None:  # noqa: A002 - the base class's name
        pass

    def do_GET(self) -> None:  # noqa: N802 - http.server's naming
        self._answer()

    def do_POST(self) -> None:  # noqa: N802
        length = int(self.headers.get("Content-Length") or 0)
        if length:
            self.rfile.read(length)
        elif self.headers.get("Transfer-Encoding", "").lower() == "chunked":
            _drain_chunked(self.rfile)
        self._answer()

    def _answer(self) -> None:
        mode = self.path.strip("/").split("/")[0].split("?")[0]
        try:
            getattr(self, "_" + mode.replace("-", "_"), self._unknown)()
        except (BrokenPipeError, ConnectionResetError, ConnectionAbortedError):
            pass                                  # the client gave up: what a good client does

    def _head(self, status: int, ctype: str, length: int | None = None, **headers: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        if length is not None:
            self.send_header("Content-Length", str(length))
        else:
            self.send_header("Connection", "close")
            self.close_connection = True
        for k, v in headers.items():
            self.send_header(k, v)
        self.end_headers()

    def _send(self, status: int, ctype: str, body: bytes) -> None:
        self._head(status, ctype, len(body))
        self.wfile.write(body)

    def _endless(self) -> None:
        self._head(200, JSON)
        self.wfile.write(b'{"head":{"vars":["n"]},"results":{"bindings":[')
        chunk = _ROW * ((1 << 20) // len(_ROW))
        while True:
            self.wfile.write(chunk)

    def _endless_nt(self) -> None:
        self._head(200, "application/n-triples")
        chunk = _TRIPLE * ((1 << 20) // len(_TRIPLE))
        while True:
            self.wfile.write(chunk)

    def _html(self) -> None:
        self._send(200, "text/html; charset=utf-8", b"<!DOCTYPE html><html><body><h1>Please log in</h1></body></html>")

    def _wrong_variable(self) -> None:
        self._send(200, JSON, b'{"head":{"vars":["x"]},"results":{"bindings":[{"x":{"type":"literal","value":"7"}}]}}')

    def _no_rows(self) -> None:
        self._send(200, JSON, b'{"head":{"vars":["n"]},"results":{"bindings":[]}}')

    def _redirect(self) -> None:
        self.send_response(302)
        self.send_header("Location", self.path)
        self.send_header("Content-Length", "0")
        self.end_headers()

    def _bad_xml(self) -> None:
        self._send(200, "application/sparql-results+xml", b"<sparql><head><variable name='n'></head><results")

    def _truncated(self) -> None:
        body = b'{"head":{"vars":["n"]},"results":{"bindings":[{"n":{"type":"literal","value":"1"}}'
        self._head(200, JSON, len(body) + 1000)
        self.wfile.write(body)
        self.wfile.flush()
        self.close_connection = True

    def _many_rows(self) -> None:
        self._send(200, JSON, b'{"head":{"vars":["n"]},"results":{"bindings":[' + _ROW * 4999 + _ROW[:-1] + b"]}}")

    def _silent(self) -> None:
        time.sleep(3600)

    def _unknown(self) -> None:
        self._send(404, "text/plain", f"unknown mode; use one of {', '.join(MODES)}".encode())


def _drain_chunked(rfile) -> None:
    while True:
        size = int(rfile.readline().split(b";")[0].strip() or b"0", 16)
        rfile.read(size + 2)
        if size == 0:
            return


class _Server(ThreadingHTTPServer):
    daemon_threads = True


@contextlib.contextmanager
def bad_endpoint() -> Iterator[str]:
    """The misbehaving server on a free loopback port; yields its base URL (add ``/<mode>/query``)."""
    server = _Server(("127.0.0.1", 0), _Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


if __name__ == "__main__":              # run by hand, or by benchmarks/remote_limits.py in a process
    import sys

    with bad_endpoint() as url:
        print(url, flush=True)
        try:
            threading.Event().wait(float(sys.argv[1]) if len(sys.argv) > 1 else 3600)
        except KeyboardInterrupt:
            pass
