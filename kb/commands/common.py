"""Arguments and helpers shared by subcommands."""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from linkkb.ontology import Dataset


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


def table(rows: Sequence[Sequence[object]], header: Sequence[str], floatfmt: str = ".3f") -> str:
    """A plain aligned text table (numbers right-aligned)."""
    def fmt(x: object) -> str:
        return format(x, floatfmt) if isinstance(x, float) else str(x)

    cells = [[fmt(x) for x in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(header)]
    numeric = [all(isinstance(r[i], (int, float)) for r in rows) and rows for i in range(len(header))]
    def line(r: Sequence[str]) -> str:
        return "  ".join(c.rjust(w) if n else c.ljust(w) for c, w, n in zip(r, widths, numeric)).rstrip()
    out = [line(list(header)), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in cells]
    return "\n".join(out)
