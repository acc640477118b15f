"""``linkkb sparql QUERY``: run a read-only SPARQL query over a knowledge base and print a table, or
write the answer in a standard format (``--format json|xml|csv|tsv`` for SELECT / ASK,
``ttl|nt|nq|trig|rdfxml|jsonld`` for CONSTRUCT / DESCRIBE; written by pyoxigraph).

Updates are refused by name unless ``--update`` (then ``KnowledgeBase.update``: checked against the
schema on a staged copy, no network unless ``--allow-network``). ``SERVICE`` calls to other
endpoints only with ``--allow-service``, and a query that runs longer than ``--timeout`` (default
30 s) or is stopped with Ctrl-C ends the command at once (see ``linkkb.sparql.guard``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from linkkb.app.commands.common import add_data_arguments, add_store_arguments, note, open_kb, seconds, table, uses_kb

NAME = "sparql"
HELP = ("run a SPARQL query (text or file) over observed and predicted facts: a table, or --format FORMAT; "
        "--update for a checked SPARQL update")
TABLE = "table"
#: linkkb.sparql.results' RESULT_FORMATS and GRAPH_FORMATS, named here so ``--help`` imports no store code.
FORMATS = ("json", "xml", "csv", "tsv", "ttl", "nt", "nq", "trig", "rdfxml", "jsonld")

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
    p.add_argument("--format", default=TABLE, metavar="FORMAT",
                   choices=[TABLE, *FORMATS],
                   help="table (default), or for SELECT/ASK json|xml|csv|tsv, for CONSTRUCT/DESCRIBE "
                   "ttl|nt|nq|trig|rdfxml|jsonld")
    p.add_argument("--update", action="store_true",
                   help="run a SPARQL update on the KB (--kb DIR); refused if it leaves an observation "
                   "invalid under the schema")
    p.add_argument("--allow-network", action="store_true", help="with --update: let LOAD and SERVICE reach the network")
    add_data_arguments(p)
    add_store_arguments(p)


def shorten(x: object, full: bool = False) -> object:
    from linkkb.store.base import IRI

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


def run_update(args: argparse.Namespace, text: str) -> int:
    """``--update``: the update through ``KnowledgeBase.update`` on the KB (a folder or a remote
    store), opened for writing."""
    from linkkb.ontology import DataFormatError
    from linkkb.sparql.guard import check_update

    if not uses_kb(args):
        raise DataFormatError("--update changes a KB: give --kb DIR or --store sparql --endpoint URL")
    check_update(text, allow_network=args.allow_network)    # before the KB is even opened
    kb = open_kb(args, read_only=False)
    try:
        changed = kb.update(text, allow_network=args.allow_network)
    finally:
        kb.close()
    note(f"updated; {changed} observed facts added or removed")
    return 0


def run(args: argparse.Namespace) -> int:
    import sys

    from linkkb.sparql.guard import check

    text = read_query(args.query)
    if args.update:
        return run_update(args, text)
    check(text, allow_service=args.allow_service)          # before the KB is even opened
    kb = open_kb(args)
    try:
        answer = kb.sparql(text, timeout=args.timeout or None, allow_service=args.allow_service,
                           terms=args.format != TABLE)
    finally:
        kb.close()
    if args.format != TABLE:
        from linkkb.sparql.results import serialize

        sys.stdout.buffer.write(serialize(answer, args.format))
        sys.stdout.flush()
        return 0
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
