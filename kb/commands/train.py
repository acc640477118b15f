"""``linkkb train``: fit a reasoner on all the data and keep the model.

``--kb DIR`` trains on the KB's observations and stores the model in ``DIR/models/<reasoner>/``,
where ``linkkb ask --kb DIR`` finds it. ``--data FILE... --out MODEL_DIR`` trains on files. Either
way the model learns from every observation except a validation split of objects for early
stopping (see ``linkkb.training``); ``--holdout`` also keeps a test split and reports its MRR.
"""

from __future__ import annotations

import argparse
import json
import time

from .common import add_data_arguments, add_kb_argument, dataset_from_args, fraction, note, table

NAME = "train"
HELP = "train a reasoner on all the data (a validation split for early stopping) and keep the model"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reasoner", default="link-ar", help="registered reasoner name (see `linkkb reasoners`)")
    add_kb_argument(p)
    add_data_arguments(p)
    p.add_argument("--out", default=None, metavar="MODEL_DIR",
                   help="folder to write the model to (needed without --kb; with --kb, an extra copy)")
    p.add_argument("--holdout", type=fraction, nargs="?", const=0.15, default=0.0, metavar="FRACTION",
                   help="keep this fraction of the objects (default 0.15) as a test split and report its MRR")
    p.add_argument("--valid", type=fraction, default=None, metavar="FRACTION",
                   help="validation fraction of the objects for early stopping (default 0.1; none below 20 objects)")
    p.add_argument("--seed", type=int, default=0, help="seed of the splits and of training (default 0)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="reasoner config overrides, values in JSON (e.g. epochs=20 lr=0.001)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def parse_overrides(items: list[str]) -> dict:
    from linkkb.ontology import DataFormatError

    out = {}
    for item in items:
        key, eq, raw = item.partition("=")
        if not eq or not key:
            raise DataFormatError(f"cannot read --set {item!r}: write KEY=VALUE, e.g. epochs=20")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError:
            out[key] = raw
    return out


def run(args: argparse.Namespace) -> int:
    from linkkb.folder import save_model_at
    from linkkb.ontology import DataFormatError
    from linkkb.rdf_io import now
    from linkkb.training import fit

    config = parse_overrides(args.set)
    t0 = time.perf_counter()
    if args.kb is not None:
        from linkkb.knowledge_base import KnowledgeBase

        if args.data:
            raise DataFormatError("give either an on-disk KB (--kb) or data files (--data), not both")
        with KnowledgeBase(path=args.kb, read_only=True, lock_timeout=args.lock_timeout, report=note) as kb:
            note(f"training {args.reasoner} on the {len(kb)} observations of {args.kb} (seed {args.seed}) ...")
            model = kb.train(args.reasoner, seed=args.seed, valid=args.valid, holdout=args.holdout, save=True,
                             progress=not args.no_progress, **config)
            trained_on = kb.training(args.reasoner)
            where = kb.model_status(args.reasoner)["path"]   # type: ignore[index]
    else:
        if args.out is None:
            raise DataFormatError("say where the model goes: --kb DIR (kept in the KB folder) or --out MODEL_DIR")
        data = dataset_from_args(args)
        note(f"training {args.reasoner} on {len(data)} observations of {data.name!r} (seed {args.seed}) ...")
        model, info = fit(args.reasoner, data, seed=args.seed, valid=args.valid, holdout=args.holdout,
                          progress=not args.no_progress, **config)
        trained_on = {"reasoner": args.reasoner, "data": data.name, "data_version": "", "observations": len(data),
                      "trained_at": now(), "info": info}
        where = None
    seconds = time.perf_counter() - t0
    if args.out is not None:
        save_model_at(args.out, model, trained_on)
    info = trained_on["info"]
    print(f"trained {args.reasoner} in {seconds:.1f} s -> {', '.join(str(p) for p in (where, args.out) if p)}")
    rows = [["train", info["train"], ""], ["valid (early stopping)", info["valid"], ""]]
    if info.get("holdout"):
        rows.append(["holdout (test)", info["holdout"], f"{info['holdout_mrr']:.3f} ({info['holdout_queries']} queries)"])
    print(table(rows, ["split", "observations", "missing-one MRR (unfiltered)"]))
    return 0
