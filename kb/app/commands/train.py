"""``linkkb train``: fit a reasoner on all the data and keep the model.

Without ``--reasoner`` it trains ``auto`` (``linkkb.reasoners.auto``: the candidate reasoner, or
blend of them, that answers the data's own validation objects best). ``--kb DIR`` trains on the KB's observations and stores the model in ``DIR/models/<reasoner>/``,
where ``linkkb ask --kb DIR`` finds it. ``--data FILE... --out MODEL_DIR`` trains on files. Either
way the model learns from every observation except a validation split of objects for early
stopping (see ``linkkb.models.fitting``); ``--holdout`` also keeps a test split and reports its MRR. ``--distributed`` (under torchrun)
trains data-parallel, each process on its shard; rank 0 writes the model
(:mod:`linkkb.reasoners.distributed`).
"""

from __future__ import annotations

import argparse
import json
import time

from linkkb.app.commands.common import (add_data_arguments, add_store_arguments, dataset_from_args, fraction,
                                        known_reasoner, note, open_kb, refuse_data_beside_kb, seed, show_progress,
                                        table, uses_kb)

NAME = "train"
HELP = "train a reasoner on all the data (a validation split for early stopping) and keep the model"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reasoner", default=None,
                   help="registered reasoner name (see `linkkb reasoners`; default auto: the candidate, or blend, "
                        "that answers the data's own validation objects best; link-ar with --distributed)")
    add_store_arguments(p)
    add_data_arguments(p)
    p.add_argument("--out", default=None, metavar="MODEL_DIR",
                   help="folder to write the model to (needed without --kb; with --kb, an extra copy)")
    p.add_argument("--holdout", type=fraction, nargs="?", const=0.15, default=0.0, metavar="FRACTION",
                   help="keep this fraction of the objects (default 0.15) as a test split and report its MRR")
    p.add_argument("--valid", type=fraction, default=None, metavar="FRACTION",
                   help="validation fraction of the objects for early stopping (default 0.1; none below 20 objects)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the splits and of training (default 0)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="reasoner config overrides, values in JSON (e.g. epochs=20 lr=0.001)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--over", default=None, metavar="NAME",
                   help="a temporal reasoner (persistence): the static reasoner it rests on (default: the stored "
                        "static model, else cooccur)")
    p.add_argument("--distributed", action="store_true",
                   help="data-parallel training (DDP, gloo) over the processes started by "
                        "`torchrun --nproc_per_node=N -m linkkb train ... --distributed`; each trains on its "
                        "shard, rank 0 writes the model")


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


def _mrr(info: dict, split: str) -> str:
    """The split's missing-one MRR cell: the value and its query count, "-" when the split is empty."""
    if not info.get(f"{split}_queries"):
        return "-"
    return f"{info[f'{split}_mrr']:.3f} ({info[f'{split}_queries']} queries)"


def run(args: argparse.Namespace) -> int:
    if args.reasoner is None:               # auto chooses on the data; data-parallel training is for one network
        args.reasoner = "link-ar" if args.distributed else "auto"
    from linkkb.app.commands.train_memory import is_temporal, train_temporal

    if is_temporal(args.reasoner):
        return train_temporal(args)
    config = parse_overrides(args.set)
    ctx = None
    if args.distributed:                    # first, so a missing torchrun is reported before any work
        from linkkb.reasoners import distributed

        ctx = distributed.init_from_env()
    try:
        code = _train(args, config, ctx)
    except BaseException:
        if ctx is not None:                 # no barrier: the other ranks may never reach it
            distributed.shutdown(wait=False)
        raise
    if ctx is not None:
        distributed.shutdown()
    return code


def _train(args: argparse.Namespace, config: dict, ctx) -> int:
    from linkkb.store.folder import save_model_at
    from linkkb.ontology import DataFormatError
    from linkkb.facts.rdf import now
    from linkkb.models.fitting import fit

    main = ctx is None or ctx.is_main       # under torchrun only rank 0 reports and writes
    known_reasoner(args.reasoner)           # a broken plugin is refused before "training ..."
    say = note if main else (lambda msg: None)
    t0 = time.perf_counter()
    if uses_kb(args):
        refuse_data_beside_kb(args)
        with open_kb(args, read_only=True, keep_models=True) as kb:
            where_from = args.kb or repr(kb.store)
            say(f"training {args.reasoner} on the {len(kb)} observations of {where_from} (seed {args.seed}"
                f"{f', {ctx.world_size} processes' if ctx else ''}) ...")
            model = kb.train(args.reasoner, seed=args.seed, valid=args.valid, holdout=args.holdout, save=main,
                             progress=show_progress(args), distributed=ctx is not None, **config)
            trained_on = kb.training(args.reasoner)
            where = kb.model_status(args.reasoner)["path"] if main else None   # type: ignore[index]
    else:
        if args.out is None:
            raise DataFormatError("say where the model goes: --kb DIR (kept in the KB folder), --store sparql "
                                  "--endpoint URL (kept beside the remote store) or --out MODEL_DIR")
        data = dataset_from_args(args)
        say(f"training {args.reasoner} on {len(data)} observations of {data.name!r} (seed {args.seed}"
            f"{f', {ctx.world_size} processes' if ctx else ''}) ...")
        model, info = fit(args.reasoner, data, seed=args.seed, valid=args.valid, holdout=args.holdout,
                          progress=show_progress(args), distributed=ctx is not None, **config)
        trained_on = {"reasoner": args.reasoner, "data": data.name, "data_version": "", "observations": len(data),
                      "trained_at": now(), "info": info}
        where = None
    seconds = time.perf_counter() - t0
    if not main:
        return 0
    if args.out is not None:
        save_model_at(args.out, model, trained_on)
    info = trained_on["info"]
    print(f"trained {args.reasoner} in {seconds:.1f} s -> {', '.join(str(p) for p in (where, args.out) if p)}")
    rows = [["train", info["train"], "-"], ["valid (early stopping)", info["valid"], _mrr(info, "valid")]]
    if info.get("folds"):                   # every object validated once, by the fold models it did not train
        rows = [[f"train + valid in {info['folds']} folds by object (out of fold)", info["valid"], _mrr(info, "valid")]]
    if info.get("holdout"):
        rows.append(["holdout (test)", info["holdout"], _mrr(info, "holdout")])
    print(table(rows, ["split", "observations", "missing-one MRR (unfiltered)"]))
    if ctx is not None:
        d = info["distributed"]
        print(f"{d['world_size']} processes ({d['backend']}): shards of {', '.join(map(str, d['shard_rows']))} "
              f"training observations, {d['batch_size_per_process']} per process and step; "
              f"weights identical on every rank: {'yes' if d['weights_identical'] else 'NO'}")
    return 0
