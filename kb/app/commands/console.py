"""``linkkb console --kb DIR``: the service on loopback with a fresh token, and the address of its
console page (the token in the address's ``#fragment``, which the browser keeps and never sends)."""

from __future__ import annotations

import argparse
import os
import secrets
import socket

from .common import add_data_arguments, add_store_arguments, note, open_kb

NAME = "console"
HELP = "serve a knowledge base on loopback and print the address of its console page (objects, ask, home, SPARQL)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_store_arguments(p)
    add_data_arguments(p)
    p.add_argument("--port", type=int, default=0, help="port on 127.0.0.1 (default: a free one)")
    p.add_argument("--token", default=None, help="the token the page must send (default: $LINKKB_SERVE_TOKEN, "
                   "else a fresh random one, printed in the address)")
    p.add_argument("--reasoner", default=None, help="reasoner for asks that name none (default: the KB's most "
                   "recently trained model, else cooccur)")


def free_port() -> int:
    """A port on loopback that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run(args: argparse.Namespace) -> int:
    try:
        from linkkb.app.service import TOKEN_ENV, serve
    except ImportError as e:
        from linkkb.ontology import LinkKBError

        raise LinkKBError(f"linkkb console needs FastAPI and uvicorn: pip install 'linkkb[serve]' ({e})") from None

    if not 0 <= args.port <= 65535:
        from linkkb.ontology import LinkKBError

        raise LinkKBError(f"--port {args.port} is not a port: give 1-65535, or 0 for a free one")
    token = args.token or os.environ.get(TOKEN_ENV) or secrets.token_urlsafe(18)
    port = args.port or free_port()
    kb = open_kb(args, read_only=False)
    print(f"linkkb console: http://127.0.0.1:{port}/#token={token}", flush=True)
    note(f"linkkb: serving {kb!r} on 127.0.0.1:{port} only; Ctrl+C stops it")
    try:
        serve(kb, "127.0.0.1", port, reasoner=args.reasoner, token=token)
    finally:
        kb.close()
    return 0
