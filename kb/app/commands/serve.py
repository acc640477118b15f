"""``linkkb serve --kb DIR``: the KB as an HTTP service (FastAPI on uvicorn) for planners."""

from __future__ import annotations

import argparse
import os

from linkkb.app.commands.common import add_data_arguments, add_store_arguments, note, open_kb, port, positive_int

NAME = "serve"
HELP = "serve a knowledge base over HTTP (observe, ask, search, SPARQL, train; OpenAPI at /docs)"


def _positive(kind: type):
    """An argparse type: a number of ``kind`` above zero."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be above 0, not {text}")
        return value
    return parse


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_store_arguments(p)
    add_data_arguments(p)
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; anything else "
                   "needs --token)")
    p.add_argument("--port", type=port, default=8000, help="port (default 8000)")
    p.add_argument("--token", default=None, help="bearer token every request but /health must send "
                   "(default: $LINKKB_SERVE_TOKEN); SPARQL updates also need --allow-updates")
    p.add_argument("--reasoner", default="link-ar", help="default reasoner for ask and search (default link-ar)")
    p.add_argument("--max-body", type=positive_int, default=8 << 20, metavar="BYTES",
                   help="largest request body in bytes; bigger ones get 413 (default 8 MiB)")
    p.add_argument("--allow-updates", action="store_true",
                   help="accept SPARQL updates at /sparql (needs --token; checked against the schema)")
    p.add_argument("--cors", nargs="+", default=[], metavar="ORIGIN",
                   help="let browser clients of these origins call the service (e.g. https://yasgui.org; "
                   "'*' for any); off by default")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="a name clients may give in the Host header besides the bound address (repeatable; "
                   "on loopback only loopback names are accepted by default)")
    p.add_argument("--query-timeout", type=_positive(float), default=30.0, metavar="SECONDS",
                   help="a SPARQL query or joint ask running longer is stopped (its worker process ended) "
                   "and answered 503 (default 30)")
    p.add_argument("--max-joint", type=_positive(int), default=100_000, metavar="N",
                   help="the most value combinations a joint ask may span; larger ones get 422 (default 100000)")
    p.add_argument("--log-level", default="warning", choices=["critical", "error", "warning", "info", "debug"])


def run(args: argparse.Namespace) -> int:
    try:
        from linkkb.app.service import TOKEN_ENV, check_bind, serve
    except ImportError as e:
        from linkkb.ontology import LinkKBError

        raise LinkKBError(f"linkkb serve needs FastAPI and uvicorn: pip install 'linkkb[serve]' ({e})") from None

    token = args.token or os.environ.get(TOKEN_ENV) or None
    check_bind(args.host, token)                 # before loading anything
    if args.allow_updates and not token:
        from linkkb.ontology import LinkKBError

        raise LinkKBError("--allow-updates needs a token (--token TOKEN or LINKKB_SERVE_TOKEN): updates "
                          "change the robot's memory")
    kb = open_kb(args, read_only=False)          # the service writes
    note(f"linkkb: serving {kb!r} on http://{args.host}:{args.port} (OpenAPI: /docs)")
    try:
        serve(kb, args.host, args.port, reasoner=args.reasoner, token=token, max_body=args.max_body,
              log_level=args.log_level, allow_hosts=tuple(args.allow_host), query_timeout=args.query_timeout,
              max_joint=args.max_joint, allow_updates=args.allow_updates, cors=tuple(args.cors))
    finally:
        kb.close()
    return 0
