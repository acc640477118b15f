"""``linkkb import FILE...``: load data files into a knowledge base, all or nothing.

All or nothing (``linkkb.io.ingest``): a bad row anywhere, Ctrl-C (SIGINT) or SIGTERM leave the KB as it
was ("cancelled, nothing imported"), kill -9 too (the next open drops the unfinished copy), and a failed
first import into a new folder leaves no folder. Importing is
idempotent: observations the KB already holds are skipped and counted (the rule, the same for every
format, is in ``KnowledgeBase.import_file``).
"""

from __future__ import annotations

import argparse
import shutil
import time

from linkkb.app.commands.common import show_progress, add_store_arguments, kb_folder, note, store_from_args, table

NAME = "import"
HELP = "import data files (JSONL, LINK .pkl, Turtle, N-Quads, TriG, JSON-LD) into a knowledge base"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE", help="data files (.jsonl, .pkl, .ttl, .nq, .nt, .trig, .jsonld)")
    p.add_argument("--schema", default=None, metavar="link|FILE|infer",
                   help="schema: 'link' (default for a new KB), a schema file, or 'infer' from the data "
                        "(new KB only); an existing KB keeps its own")
    add_store_arguments(p)


def run(args: argparse.Namespace) -> int:
    from linkkb.store.interrupts import Cancelled, cancellable, deferred
    from linkkb.knowledge_base import META_FILE, KnowledgeBase

    start = time.perf_counter()
    store = store_from_args(args)
    folder = kb_folder(args, store)        # --kb DIR, or a remote store's own folder
    new_folder = folder is not None and not folder.exists()
    exists = folder is not None and (folder / META_FILE).exists()
    kb = None
    n = None
    try:
        with cancellable():                 # SIGTERM too: undo, then say so
            if exists:
                kb = KnowledgeBase(path=folder, store=store, lock_timeout=args.lock_timeout, report=note)
                n = kb.import_file(args.files, schema=args.schema, progress=show_progress(args), report=note)
            elif args.schema == "infer":
                kb = KnowledgeBase(store=store, path=folder, lock_timeout=args.lock_timeout, report=note)
                n = kb.import_file(args.files, schema="infer", progress=show_progress(args), report=note)
            else:
                kb = KnowledgeBase(args.schema or "link", store=store, path=folder,
                                   lock_timeout=args.lock_timeout, report=note)
                n = kb.import_file(args.files, progress=show_progress(args), report=note)
    except BaseException as e:
        committed = kb is not None and kb.writes > 0    # the signal came after the commit
        if kb is not None:
            kb.close()
        if committed:
            note(f"interrupted after the import was committed: {n if n is not None else 'all'} "
                 "observations imported")
            raise SystemExit(130 if isinstance(e, KeyboardInterrupt) else 1) from None
        if new_folder and folder is not None:
            shutil.rmtree(folder, ignore_errors=True)       # a failed first import leaves no folder
        if isinstance(e, KeyboardInterrupt):
            raise Cancelled(getattr(e, "signum", 2)) from None
        raise
    with deferred():                        # committed: a signal now must not look like a failure
        total, kind = len(kb), kb.store.kind     # not kb.stats(): its scans take longer than a big import
        kb.close()
    seconds = time.perf_counter() - start
    print(table([[int(n), n.skipped, total, f"{seconds:.2f}"]],
                ["imported", "already in the KB (skipped)", "observations in the KB", "seconds"]))
    if n.skipped and not n:
        note(f"nothing imported: all {n.skipped} observations are already in the KB")
    elif n.skipped:
        note(f"skipped {n.skipped} observations the KB already holds")
    if args.kb is None and kind != "sparql":
        note("note: imported into an in-memory KB that is now discarded; use --kb DIR to keep it")
    return 0
