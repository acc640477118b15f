"""``linkkb ask``: answer a partial query with a ranked distribution.

With ``--kb DIR`` it answers with the model stored in the folder for that reasoner (``linkkb train
--kb DIR``), without retraining, and warns when the KB's observations changed since that model was
trained. The query is checked against the schema before any reasoner is loaded or trained.
"""

from __future__ import annotations

import argparse
import json
import warnings

from linkkb.app.commands.common import (add_data_arguments, add_store_arguments, answering_kb, known_reasoner, note,
                                        positive_int, seed, uses_kb)

NAME = "ask"
HELP = ('answer a partial query, e.g. linkkb ask "class=cup material=glass" --target location, '
        'or a command in words: linkkb ask "find a clean glass cup"')


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("known", nargs="?", default="", help='known pairs: "role=value role=value ..." (may be empty), '
                   'or a command in words ("find a clean glass cup"; see linkkb.app.commands.ask_command)')
    p.add_argument("--target", default=None, help="target role, or several separated by commas (room,location); "
                   "a command in words chooses its own")
    p.add_argument("--partial", action="store_true", help="answer a command even if some words were not understood")
    p.add_argument("--reasoner", default=None,
                   help="registered reasoner (default: the one in --model, else the KB's most recently trained "
                   "model, else cooccur)")
    p.add_argument("--model", default=None, metavar="DIR", help="use a saved model folder instead of training")
    add_store_arguments(p)
    add_data_arguments(p)
    p.add_argument("--top", type=positive_int, default=5, help="how many values to show (default 5)")
    p.add_argument("--seed", type=seed, default=0, help="seed of training when no model is stored (default 0)")
    p.add_argument("--json", action="store_true", help="print the distribution as JSON")
    p.add_argument("--object", default=None, metavar="ID", help="about this known object (its history)")
    p.add_argument("--at", default=None, metavar="TIME", help="with --object: at this ISO-8601 time "
                   "(default: the KB's latest sighting)")


def run(args: argparse.Namespace) -> int:
    from linkkb.knowledge_base import StaleModelWarning
    from linkkb.ontology import ModelError, Query, QueryError

    from linkkb.app.commands.ask_command import answer_command, check_command, is_command

    command = args.target is None and is_command(args.known)
    if args.target is None and not command:
        raise QueryError('give --target ROLE for role=value pairs (or ask in words: linkkb ask "find a cup")')
    if args.at is not None and args.object is None:
        raise QueryError("--at TIME needs --object ID: a time asks about a known object's history (without one "
                         "the answer is about a new object and does not depend on the time)")
    if not command:
        targets = [t.strip() for t in args.target.split(",") if t.strip()]
        query = Query.make(args.known, targets[0] if len(targets) == 1 else targets)
    stored = uses_kb(args)
    kb = answering_kb(args)
    try:
        if command:                                    # unknown words stop it before anything is trained
            check_command(kb.schema, args.known, args.partial)
        else:
            kb.check_query(query)                      # before anything is loaded or trained
        if args.model:
            model = kb.use(args.model)
            if args.reasoner and args.reasoner != model.name:
                raise ModelError(f"{args.model} holds a {model.name!r} model, not {args.reasoner!r}; "
                                 f"drop --reasoner or give a {args.reasoner} model folder")
            name = model.name
        else:
            name = args.reasoner or kb.default_reasoner()      # one rule for every surface (linkkb.models.cache)
            status = kb.model_status(name) if stored else None
            if status is not None and args.object is not None and not status["stale"]:
                pass                                   # object memory loads it only if it must ask it
            elif status is not None:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", StaleModelWarning)
                    kb.reasoner(name)                  # the stored model (warns when it is stale)
                for w in caught:
                    note(f"warning: {w.message}")
            else:
                where = (f"no stored {name} model in {kb.path or repr(kb.store)} (keep one with 'linkkb train "
                         f"{_kb_options(args)} --reasoner {name}'); " if stored and args.reasoner else
                         f"no trained model in {kb.path or repr(kb.store)} (keep one with 'linkkb train "
                         f"{_kb_options(args)}'): " if stored else "")
                known_reasoner(name)                   # a broken plugin is refused before "training ..."
                note(f"{where}training {name} on {len(kb)} observations (seed {args.seed}) ...")
                kb.train(name, seed=args.seed, save=False)
        if command:
            return answer_command(kb, args.known, name, args.top, args.json, args.partial, note)
        if args.object is not None or args.at is not None:
            return _print(kb.ask(query, reasoner=name, object=args.object, at=args.at), args, name)
        dist = kb.ask(query, reasoner=name, top_k=args.top)
    finally:
        kb.close()
    if args.json:
        print(json.dumps(dist.as_dict()))
    else:
        print(f"{{{args.known or ''}}} -> {', '.join(targets)} ? ({name})")
        print(dist.table(args.top))
    return 0


def _print(dist, args: argparse.Namespace, name: str) -> int:
    """An object-anchored answer, with the time it is about, the last sighting, any conflicts and
    the note of an answer from untimed observations only."""
    if args.json:
        print(json.dumps(dist.as_dict()))
        return 0
    at = dist.at or "no time (the KB holds no timed sighting)"
    seen = f"last seen {dist.last_seen}" if dist.last_seen else "never seen at a time"
    print(f"object {dist.object_id} at {at} ({seen}) -> {dist.role} ? ({dist.reasoner})")
    if dist.note:
        print(f"note: {dist.note}")
    for role, values in dist.conflicts.items():
        print(f"conflict: {role} was reported as {', '.join(values)}")
    print(dist.table(args.top))
    return 0


def _kb_options(args: argparse.Namespace) -> str:
    """The options that name this command's KB, to repeat in a hint."""
    if args.kb:
        return f"--kb {args.kb}"
    return "--store sparql" + (f" --endpoint {args.endpoint}" if args.endpoint else "")
