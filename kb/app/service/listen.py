"""Starting the service: the socket bound before anything is announced, the KB folder's owner record
(:mod:`linkkb.store.served`) while it serves, and the access log.

The socket is bound here, not by uvicorn, so that a port out of range or in use is one error before
the service says it serves, and so that ``--port 0`` serves on the free port the kernel picked (the
announcement and the owner record name the port actually bound).
"""

from __future__ import annotations

import errno
import logging
import socket
from pathlib import Path
from typing import Any, Callable

from linkkb.ontology import LinkKBError

ACCESS_LOG = "linkkb.access"


def bind(host: str, port: int) -> socket.socket:
    """A TCP socket bound to ``host:port`` (not yet listening), or one clear error naming the problem."""
    if not 0 <= port <= 65535:
        raise LinkKBError(f"--port {port} is out of range: use a port from 1 to 65535 (0: any free port)")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as e:
        raise LinkKBError(f"--host {host!r} is not an address this machine can bind ({e.strerror})") from None
    family, _, _, _, address = infos[0]
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(address)
    except OSError as e:
        sock.close()
        if e.errno == errno.EADDRINUSE:
            raise LinkKBError(f"port {port} on {host} is in use by another program: stop it, or choose "
                              "another with --port N (--port 0 picks a free one)") from None
        if e.errno == errno.EACCES:
            raise LinkKBError(f"port {port} on {host} needs privileges this user lacks: use a port above 1023") from None
        raise LinkKBError(f"cannot listen on {host}:{port}: {e.strerror}") from None
    sock.set_inheritable(True)
    return sock


def local_url(host: str, sock: socket.socket) -> str:
    """The URL a process on this machine reaches the service at (loopback for a wildcard bind)."""
    port = sock.getsockname()[1]
    name = {"0.0.0.0": "127.0.0.1", "": "127.0.0.1", "::": "::1", "localhost": "127.0.0.1"}.get(host, host)
    return f"http://[{name}]:{port}" if ":" in name else f"http://{name}:{port}"


class AccessLog:
    """One line per request at info: method, path, status, milliseconds (``linkkb.access``)."""

    def __init__(self) -> None:
        self.logger = logging.getLogger(ACCESS_LOG)

    def __call__(self, method: str, path: str, status: int, seconds: float) -> None:
        if self.logger.isEnabledFor(logging.INFO):
            self.logger.info("%s %s %d %.1f ms", method, path, status, seconds * 1000)


class OneLineCuts(logging.Filter):
    """uvicorn logs an exception that ends a response with its traceback; an answer cut on purpose
    (:class:`~.query_pool.AnswerCut`) becomes one warning line."""

    def filter(self, record: logging.LogRecord) -> bool:
        from linkkb.app.service.query_pool import AnswerCut

        error = record.exc_info[1] if record.exc_info else None
        while isinstance(error, BaseExceptionGroup) and error.exceptions:
            error = error.exceptions[0]
        if isinstance(error, AnswerCut):
            record.msg, record.args, record.exc_info, record.exc_text = f"linkkb: {error}", (), None, None
            record.levelno, record.levelname = logging.WARNING, "WARNING"
        return True


def configure_logging(level: str) -> None:
    """Access lines (and the service's own messages) to stderr at ``level``; cut answers as one line."""
    uvicorn_errors = logging.getLogger("uvicorn.error")
    if not any(isinstance(f, OneLineCuts) for f in uvicorn_errors.filters):
        uvicorn_errors.addFilter(OneLineCuts())
    logger = logging.getLogger("linkkb")
    if not any(h.get_name() == "linkkb-stderr" for h in logger.handlers):
        handler = logging.StreamHandler()
        handler.set_name("linkkb-stderr")
        handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(message)s"))
        logger.addHandler(handler)
    logger.setLevel(level.upper())
    logger.propagate = False


def run(app: Any, sock: socket.socket, host: str, log_level: str, folder: Path | None, token: str | None,
        announce: Callable[[str], None] | None) -> None:
    """Serve ``app`` on ``sock`` until interrupted; while it serves, ``folder`` (a KB folder) records
    this server as its owner, so other processes read through it."""
    import uvicorn

    from linkkb.store.served import clear_owner, write_owner

    url = local_url(host, sock)
    config = uvicorn.Config(app, log_level="warning" if log_level in ("info", "debug") else log_level,
                            access_log=False, lifespan="on")
    configure_logging(log_level)            # after uvicorn's own logging configuration
    server = uvicorn.Server(config)
    if folder is not None:
        write_owner(folder, url, token)     # before listening: whoever can connect finds the record
    try:
        sock.listen(2048)
        if announce is not None:
            announce(url)
        server.run(sockets=[sock])
    finally:
        if folder is not None:
            clear_owner(folder)
        sock.close()

