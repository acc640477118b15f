"""``linkkb export OUT``: write a knowledge base as N-Quads, TriG, Turtle, N-Triples or JSONL.

``OUT`` ``-`` writes to standard output (N-Quads unless ``--format``); a file is written atomically;
a symbolic link, device, FIFO or socket is refused with one line (see ``linkkb.io.export``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from linkkb.app.commands.common import add_data_arguments, add_store_arguments, note, open_kb

NAME = "export"
HELP = "export a knowledge base (default: the built-in world) as RDF or JSONL"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("out", metavar="OUT", help="output file ('-': standard output, N-Quads unless --format); the "
                   "format follows its suffix unless --format is given")
    p.add_argument("--format", default=None, choices=["nq", "trig", "ttl", "nt", "jsonl"],
                   help="nq/trig keep the observed and predicted graphs; ttl/nt merge them; jsonl: observations only")
    p.add_argument("--no-predictions", action="store_true", help="leave the predicted graph out")
    add_data_arguments(p)
    add_store_arguments(p)


def run(args: argparse.Namespace) -> int:
    from linkkb.facts.rdf import export_format

    from linkkb.io.export import STDOUT, STDOUT_FORMAT, check_target

    if args.out != STDOUT:
        export_format(args.out, args.format)       # a bad format or target before the KB is opened
        check_target(Path(args.out))
    from linkkb.store.interrupts import cancellable

    kb = open_kb(args)
    try:
        with cancellable():                 # SIGTERM as Ctrl-C: the temporary file is removed, then said
            path = kb.export(args.out, args.format, predictions=not args.no_predictions)
        s = kb.stats()
    finally:
        kb.close()
    fmt = args.format or STDOUT_FORMAT if path == STDOUT else export_format(path, args.format)
    note(f"wrote {'standard output' if path == STDOUT else path} ({fmt}): {s.observations} observations, "
         f"{s.predictions} predictions, {s.triples} triples")
    return 0
