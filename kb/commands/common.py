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
                   help="store kind: 'oxigraph' (default), 'memory' (rdflib) ")
    p.add_argument("--kb", default=None, metavar="DIR", help="on-disk KB folder (Oxigraph); default: in memory")


def note(msg: str) -> None:
    print(msg, file=sys.stderr)


def dataset_from_args(args: argparse.Namespace) -> Dataset:
    from linkkb.sources import load_dataset

    return load_dataset(args.data, args.schema, report=note)
