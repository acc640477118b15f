"""Arguments and helpers shared by subcommands."""

from __future__ import annotations

import argparse
import sys

from linkkb.ontology import Dataset
from linkkb.ontology.text import table  # noqa: F401  (re-exported for the commands)


def add_data_arguments(p: argparse.ArgumentParser, required: bool = False) -> None:
    """``--data FILE ...`` (JSONL, LINK pickle or RDF; default: the built-in world) and ``--schema``."""
    p.add_argument("--data", nargs="+", default=[], required=required, metavar="FILE",
                   help="data files: .jsonl, LINK .pkl, .ttl/.nq (default: the built-in household world)")
    p.add_argument("--schema", default="link", metavar="link|FILE|infer",
                   help="schema: 'link' (default), a Turtle/JSON schema file, or 'infer' from the data")


def add_store_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--store", default=None, metavar="KIND",
                   help="store kind: 'oxigraph' (default), 'memory' (rdflib), 'sparql' (remote, with --endpoint)")
    add_kb_argument(p)
    g = p.add_argument_group("remote SPARQL store (--store sparql; credentials from LINKKB_SPARQL_USER/"
                             "PASSWORD or LINKKB_SPARQL_TOKEN)")
    g.add_argument("--endpoint", default=None, metavar="URL", help="SPARQL 1.1 query URL")
    g.add_argument("--update-endpoint", default=None, metavar="URL",
                   help="SPARQL 1.1 update URL (default: .../query -> .../update, else the query URL)")
    g.add_argument("--gsp-endpoint", default=None, metavar="URL",
                   help="Graph Store Protocol URL for bulk writes and reads (optional)")


def store_from_args(args: argparse.Namespace):
    """``--store`` as given, or the remote store when ``--store sparql`` / ``--endpoint`` is used."""
    kind = getattr(args, "store", None)
    endpoint = getattr(args, "endpoint", None)
    if endpoint is None and kind != "sparql":
        return kind
    from linkkb.stores import open_store

    if kind not in (None, "sparql"):
        from linkkb.ontology import LinkKBError

        raise LinkKBError(f"--endpoint is for --store sparql, not --store {kind}")
    if endpoint is None and getattr(args, "kb", None):
        return "sparql"                     # the KB folder's kb.json names the endpoint
    return open_store("sparql", endpoint=endpoint, update=args.update_endpoint, gsp=args.gsp_endpoint)


def add_kb_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--kb", default=None, metavar="DIR", help="on-disk KB folder (Oxigraph); default: in memory")
    p.add_argument("--lock-timeout", type=seconds, default=30.0, metavar="SECONDS",
                   help="how long to wait while another process writes the KB folder (default 30)")


def _checked(text: str, convert, what: str, ok, must: str):
    """``convert(text)`` for argparse, or one clear error: not ``what`` at all, or not ``ok`` (``must``)."""
    try:
        x = convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
    if not ok(x):
        raise argparse.ArgumentTypeError(f"{must}, not {text.strip()}")
    return x


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _checked(text, int, "a whole number", lambda n: n >= 1, "must be at least 1")


def seconds(text: str) -> float:
    """argparse type: a number of seconds >= 0."""
    return _checked(text, float, "a number of seconds", lambda x: 0 <= x < float("inf"),
                    "must be a number of seconds >= 0")


def fraction(text: str) -> float:
    """argparse type: a fraction in (0, 1)."""
    return _checked(text, float, "a number", lambda x: 0 < x < 1, "must be a fraction between 0 and 1")


def note(msg: str) -> None:
    print(msg, file=sys.stderr)


def dataset_from_args(args: argparse.Namespace) -> Dataset:
    from linkkb.sources import load_dataset

    return load_dataset(args.data, args.schema, report=note)
