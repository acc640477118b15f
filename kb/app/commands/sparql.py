"""``linkkb sparql QUERY``: run a read-only SPARQL query over a knowledge base and print a table.

Updates are refused by name, ``SERVICE`` calls to other endpoints only with ``--allow-service``,
and a query that runs longer than ``--timeout`` (default 30 s) or is stopped with Ctrl-C ends the
command at once (see ``linkkb.sparql_guard``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_data_arguments, add_store_arguments, note, open_kb, seconds, table

NAME = "sparql"
HELP = "run a read-only SPARQL query (text or file) over observed and predicted facts; prints a table"

_SHORT = {"https://w3id.org/linkkb/ontology#": "lk:", "https://w3id.org/linkkb/value/": "val:",
          "http://www.w3.org/ns/prov#": "prov:", "http://www.w3.org/1999/02/22-rdf-syntax-ns#": "rdf:"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("query", metavar="QUERY_OR_FILE",
                   help="a SPARQL query or a file holding one (prefixes lk, val, prov, rdf, rdfs, skos, xsd are predeclared)")
    p.add_argument("--full-iris", action="store_true", help="print IRIs in full instead of lk:/val: short forms")
    p.add_argument("--timeout", type=seconds, default=30.0, metavar="SECONDS",
                   help="abandon the query after this many seconds (default 30; 0: no limit)")
    p.add_argument("--allow-service", action="store_true",
                   help="let SERVICE clauses call other SPARQL endpoints over the network")
    add_data_arguments(p)
    add_store_arguments(p)


def shorten(x: object, full: bool = False) -> object:
    from linkkb.store import IRI

    if x is None:
        return ""
    if isinstance(x, IRI) and not full:
        for long, short in _SHORT.items():
            if x.startswith(long):
                return short + x[len(long):]
    return x


def read_query(text: str) -> str:
    """The query itself, or the text of the file it names."""
    from linkkb.ontology import DataFormatError

    if len(text) < 4096 and "{" not in text and Path(text).is_file():
        try:
            return Path(text).read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise DataFormatError(f"{text} is not UTF-8 text (a SPARQL query file must be text)") from None
    return text


def run(args: argparse.Namespace) -> int:
    from linkkb.sparql_guard import check

    text = read_query(args.query)
    check(text, allow_service=args.allow_service)          # before the KB is even opened
    kb = open_kb(args)
    try:
        answer = kb.sparql(text, timeout=args.timeout or None, allow_service=args.allow_service)
    finally:
        kb.close()
    if isinstance(answer, bool):
        print("true" if answer else "false")
    elif hasattr(answer, "variables"):
        rows = [[shorten(v, args.full_iris) for v in r] for r in answer.tuples()]
        print(table(rows, answer.variables))
        note(f"{len(rows)} rows")
    else:
        print(table([[shorten(v, args.full_iris) for v in t] for t in answer], ["subject", "predicate", "object"]))
        note(f"{len(answer)} triples")
    return 0
