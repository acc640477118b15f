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


def _nonnegative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, not {text}")
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_store_arguments(p)
    add_data_arguments(p)
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; anything else "
                   "needs --token)")
    p.add_argument("--port", type=port, default=8000, help="port, 0-65535 (default 8000; 0: any free port, the "
                   "one served is printed)")
    p.add_argument("--token", default=None, help="bearer token every request but /health must send "
                   "(default: $LINKKB_SERVE_TOKEN); SPARQL updates also need --allow-updates")
    p.add_argument("--reasoner", default=None, help="reasoner for asks that name none (default: the KB's most "
                   "recently trained model, else cooccur)")
    p.add_argument("--max-body", type=positive_int, default=8 << 20, metavar="BYTES",
                   help="largest request body in bytes; bigger ones get 413 (default 8 MiB)")
    p.add_argument("--allow-updates", action="store_true",
                   help="accept SPARQL updates at /sparql (needs --token; checked against the schema)")
    p.add_argument("--allow-drop-all", action="store_true",
                   help="with --allow-updates, also accept DROP ALL / CLEAR ALL, which empty the KB (refused "
                   "with 403 otherwise)")
    p.add_argument("--cors", nargs="+", default=[], metavar="ORIGIN",
                   help="let browser clients of these origins call the service (e.g. https://yasgui.org; "
                   "'*' for any); off by default")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="a name clients may give in the Host header besides the bound address (repeatable; "
                   "on loopback only loopback names are accepted by default)")
    p.add_argument("--query-timeout", type=_positive(float), default=30.0, metavar="SECONDS",
                   help="a SPARQL query or joint ask running longer is stopped and answered 503; a request "
                   "may ask for less with timeout=SECONDS (default 30)")
    p.add_argument("--workers", type=_positive(int), default=None, metavar="N",
                   help="SPARQL queries answered at once (default: one per core, 2 to 8)")
    p.add_argument("--queue", type=_nonnegative_int, default=None, metavar="N",
                   help="SPARQL queries that may wait for a worker; more get 503 with Retry-After "
                   "(default: 4 per worker)")
    p.add_argument("--max-joint", type=_positive(int), default=100_000, metavar="N",
                   help="the most value combinations a joint ask may span; larger ones get 422 (default 100000)")
    p.add_argument("--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"],
                   help="what is logged to stderr (default info: one access line per request, with method, "
                   "path, status and milliseconds)")
    p.add_argument("--quiet", action="store_true", help="no access log (the same as --log-level warning)")


def _level(args: argparse.Namespace) -> str:
    """The log level: ``--quiet`` drops the access log (info lines), keeping warnings and errors."""
    return "warning" if args.quiet and args.log_level in ("info", "debug") else args.log_level


def run(args: argparse.Namespace) -> int:
    try:
        from linkkb.app.service import TOKEN_ENV, check_bind, check_token, serve
        from linkkb.app.service.listen import bind
    except ImportError as e:
        from linkkb.ontology import LinkKBError

        raise LinkKBError(f"linkkb serve needs FastAPI and uvicorn: pip install 'linkkb[serve]' ({e})") from None

    token = check_token(args.token if args.token is not None else os.environ.get(TOKEN_ENV))
    check_bind(args.host, token)                 # before loading anything
    if args.allow_updates and not token:
        from linkkb.ontology import LinkKBError

        raise LinkKBError("--allow-updates needs a token (--token TOKEN or LINKKB_SERVE_TOKEN): updates "
                          "change the robot's memory")
    bind(args.host, args.port).close()           # a port out of range or in use: said before loading
    kb = open_kb(args, read_only=False)          # the service writes
    try:
        serve(kb, args.host, args.port, reasoner=args.reasoner, token=token, max_body=args.max_body,
              log_level=_level(args), allow_hosts=tuple(args.allow_host), query_timeout=args.query_timeout,
              max_joint=args.max_joint, allow_updates=args.allow_updates, cors=tuple(args.cors),
              workers=args.workers, queue=args.queue, allow_drop_all=args.allow_drop_all,
              announce=lambda url: note(f"linkkb: serving {kb!r} on {url} (OpenAPI: /docs)"))
    finally:
        kb.close()
    return 0
