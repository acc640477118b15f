"""``linkkb infer --kb DIR``: answer roles for the KB's objects with the folder's stored model and
write the answers back as predictions (uncertain facts with provenance; see ``linkkb.models.infer``).

The model is the one ``linkkb train --kb DIR --reasoner R`` stored (a warning says when the KB's
observations changed since); without one, the reasoner is trained now (not stored). Without
``--reasoner``, the KB's default answers: its most recently trained model, else ``cooccur``. The KB is
opened as a writer: other writers wait, and so do readers while the predictions are written.
"""

from __future__ import annotations

import argparse
import warnings

from linkkb.app.commands.common import show_progress, add_store_arguments, note, open_kb, positive_int, uses_kb

NAME = "infer"
HELP = "predict roles for the KB's objects with the stored model and write them back as predictions"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--roles", default=None,
                   help="roles to predict, comma-separated (default: the schema's lk:inferRoles, room,location for link)")
    p.add_argument("--objects", nargs="+", default=None, metavar="ID", help="object ids (default: every object)")
    p.add_argument("--reasoner", default=None, help="reasoner whose stored model answers (default: the KB's most "
                   "recently trained model, else cooccur)")
    p.add_argument("--top", type=positive_int, default=5, help="predictions kept per object and role (default 5)")
    add_store_arguments(p)


def run(args: argparse.Namespace) -> int:
    from linkkb.store.interrupts import cancellable
    from linkkb.knowledge_base import StaleModelWarning
    from linkkb.ontology import DataFormatError

    if not uses_kb(args):
        raise DataFormatError("linkkb infer writes into a KB: give --kb DIR or --store sparql --endpoint URL")
    roles = None if args.roles is None else [r.strip() for r in args.roles.split(",") if r.strip()]
    with cancellable(), open_kb(args, read_only=False) as kb:
        for r in roles or ():
            kb.schema.role(r)                              # unknown roles named before anything runs
        name = args.reasoner or kb.default_reasoner()
        if kb.model_status(name) is not None:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", StaleModelWarning)
                kb.reasoner(name)
            for w in caught:
                note(f"warning: {w.message}")
        else:
            note(f"no stored {name} model in {kb.path}; training one now (not stored) ..." if args.reasoner else
                 f"no trained model in {kb.path} (keep one with 'linkkb train --kb {kb.path}'): "
                 f"training {name} now (not stored) ...")
            kb.train(name, save=False)
        report = kb.infer(args.objects, roles, reasoner=name, top_k=args.top, progress=show_progress(args))
    print(report)
    return 0
