"""``linkkb train``: fit a reasoner on data and save its model folder."""

from __future__ import annotations

import argparse
import json
import time

from .common import add_data_arguments, dataset_from_args, note, table

NAME = "train"
HELP = "train a reasoner on data (object-level split, validation for model selection) and save it"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reasoner", default="link-ar", help="registered reasoner name (see `linkkb reasoners`)")
    add_data_arguments(p)
    p.add_argument("--out", required=True, metavar="MODEL_DIR", help="folder to write the model to")
    p.add_argument("--seed", type=int, default=0, help="seed of the split and of training (default 0)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="reasoner config overrides, values in JSON (e.g. epochs=20 lr=0.001)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def parse_overrides(items: list[str]) -> dict:
    out = {}
    for item in items:
        key, _, raw = item.partition("=")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError:
            out[key] = raw
    return out


def run(args: argparse.Namespace) -> int:
    from linkkb.reasoners import create
    from linkkb.reasoners.metrics import missing_one, quick_mrr

    data = dataset_from_args(args)
    train, valid, test = data.split(seed=args.seed)
    note(f"data {data.name!r}: {len(data)} observations; split by object (seed {args.seed}): "
         f"{len(train)} train / {len(valid)} valid / {len(test)} test")
    model = create(args.reasoner, data.schema, **parse_overrides(args.set))
    t0 = time.perf_counter()
    model.fit(train, valid, seed=args.seed, progress=not args.no_progress)
    seconds = time.perf_counter() - t0
    model.fit_info.setdefault("train_seconds", seconds)
    rows = []
    for part in (valid, test):
        batch, true, _ = missing_one(part)
        rows.append([part.part, len(true), quick_mrr(model.predict(batch), data.schema, batch, true)])
    path = model.save(args.out)
    print(f"trained {args.reasoner} in {seconds:.1f} s -> {path}")
    print(table(rows, ["split", "queries", "missing-one MRR (unfiltered)"]))
    return 0
