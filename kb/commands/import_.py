"""``linkkb import FILE...``: load data files into a knowledge base, all or nothing."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from .common import store_from_args, add_store_arguments, note, table

NAME = "import"
HELP = "import data files (JSONL, LINK .pkl, Turtle, N-Quads, TriG, JSON-LD) into a knowledge base"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE", help="data files (.jsonl, .pkl, .ttl, .nq, .nt, .trig, .jsonld)")
    p.add_argument("--schema", default=None, metavar="link|FILE|infer",
                   help="schema: 'link' (default for a new KB), a schema file, or 'infer' from the data "
                        "(new KB only); an existing KB keeps its own")
    add_store_arguments(p)


def run(args: argparse.Namespace) -> int:
    from linkkb.knowledge_base import META_FILE, KnowledgeBase

    start = time.perf_counter()
    exists = args.kb is not None and (Path(args.kb) / META_FILE).exists()
    if exists:
        kb = KnowledgeBase(path=args.kb, store=store_from_args(args))
        n = kb.import_file(args.files, schema=args.schema, progress=True, report=note)
    elif args.schema == "infer":
        kb = KnowledgeBase(store=store_from_args(args), path=args.kb)
        n = kb.import_file(args.files, schema="infer", progress=True, report=note)
    else:
        kb = KnowledgeBase(args.schema or "link", store=store_from_args(args), path=args.kb)
        n = kb.import_file(args.files, progress=True, report=note)
    seconds = time.perf_counter() - start
    s = kb.stats()
    kb.close()
    print(table([[n, s.observations, s.objects, s.triples, f"{seconds:.2f}"]],
                ["imported", "observations", "objects", "triples", "seconds"]))
    if args.kb is None and s.store != "sparql":
        note("note: imported into an in-memory KB that is now discarded; use --kb DIR to keep it")
    return 0
