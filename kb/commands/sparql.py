"""``linkkb sparql QUERY``: run a SPARQL query over a knowledge base and print the answer as a table."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import store_from_args, add_data_arguments, add_store_arguments, note, table

NAME = "sparql"
HELP = "run a SPARQL query (text or file) over observed and predicted facts; prints a table"

_SHORT = {"https://w3id.org/linkkb/ontology#": "lk:", "https://w3id.org/linkkb/value/": "val:",
          "http://www.w3.org/ns/prov#": "prov:", "http://www.w3.org/1999/02/22-rdf-syntax-ns#": "rdf:"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("query", metavar="QUERY_OR_FILE",
                   help="a SPARQL query or a file holding one (prefixes lk, val, prov, rdf, rdfs, skos, xsd are predeclared)")
    p.add_argument("--full-iris", action="store_true", help="print IRIs in full instead of lk:/val: short forms")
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


def run(args: argparse.Namespace) -> int:
    from linkkb.knowledge_base import KnowledgeBase

    text = args.query
    if len(text) < 4096 and "{" not in text and Path(text).is_file():
        text = Path(text).read_text()
    kb = KnowledgeBase.open(args.kb, store_from_args(args), args.data, args.schema, report=note)
    answer = kb.sparql(text)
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
