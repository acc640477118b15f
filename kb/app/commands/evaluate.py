"""``linkkb evaluate``: compare reasoners on the paper's tasks and print Table 3 / Table 5 / Fig. 6
style tables (see docs/evaluation.md for the protocol, the query-file format and the JSON schema)."""

from __future__ import annotations

import argparse
import json

from linkkb.ontology import DataFormatError

from linkkb.app.commands.common import (add_data_arguments, add_store_arguments, note, open_kb, positive_int,
                                        seconds, show_progress, uses_kb)

NAME = "evaluate"
HELP = "evaluate reasoners (missing-one, known-k, object search, or a query file) over seeds"

DEFAULT_REASONERS = "link-ae,link-ar,tucker-plus,cooccur,bayes"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reasoners", default=DEFAULT_REASONERS, metavar="A,B,...",
                   help=f"reasoner names, comma-separated (default: {DEFAULT_REASONERS})")
    p.add_argument("--task", default="missing-one", metavar="TASK",
                   help="missing-one (default), known-k, object-search, several comma-separated, or all "
                        "(one training per reasoner and seed serves every task); object-tracking: known "
                        "objects over time on the temporal household world")
    p.add_argument("--seeds", default="0", metavar="SEEDS", help="e.g. 0-4 or 0,3,7 (default: 0)")
    add_data_arguments(p)
    add_store_arguments(p)
    p.add_argument("--train", nargs="+", default=None, metavar="FILE", help="train split file(s) (fixed split)")
    p.add_argument("--valid", nargs="+", default=None, metavar="FILE", help="validation split file(s)")
    p.add_argument("--test", nargs="+", default=None, metavar="FILE", help="test split file(s)")
    p.add_argument("--queries", default=None, metavar="FILE",
                   help="evaluate exactly the queries of this JSONL file instead of generating them")
    p.add_argument("--k-max", type=positive_int, default=17, metavar="K", help="known-k: largest k (default 17)")
    p.add_argument("--samples", type=positive_int, default=500, metavar="N", help="known-k: samples per k (default 500)")
    p.add_argument("--search-roles", default=None, metavar="OUTER,INNER",
                   help="object search: the two roles whose value pairs are ranked (default: the schema's "
                        "search targets, lk:searchTargets)")
    p.add_argument("--set", action="append", default=[], metavar="REASONER.KEY=VALUE",
                   help="reasoner config override (VALUE is JSON, else a string), e.g. link-ae.epochs=20")
    p.add_argument("--json", default=None, metavar="FILE", help="write the full results as JSON")
    p.add_argument("--plots", default=None, metavar="DIR", help="write PNG figures to DIR")
    p.add_argument("--save-queries", default=None, metavar="PREFIX",
                   help="write the generated queries as query files PREFIX.seed<N>.<task>.jsonl")
    p.add_argument("--threads", type=positive_int, default=None, metavar="N",
                   help="torch threads for the reasoners (default: torch's; 1 is often fastest on a busy machine)")
    p.add_argument("--budget", type=seconds, default=None, metavar="SECONDS",
                   help="time budget: after each run it says what the other runs would cost, and no run starts "
                        "that would take the evaluation past SECONDS (the results say what was left out)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no line per finished run")
    p.add_argument("--verbose", action="store_true", help="also show each reasoner's own training progress")


def parse_sets(items: list[str]) -> dict[str, dict]:
    """``["link-ae.epochs=20", "tucker.lr=1e-3"]`` -> ``{"link-ae": {"epochs": 20}, "tucker": {"lr": 0.001}}``."""
    out: dict[str, dict] = {}
    for item in items:
        head, eq, value = item.partition("=")
        name, dot, key = head.rpartition(".")
        if not eq or not dot or not name or not key:
            raise DataFormatError(f"cannot read --set {item!r}: write REASONER.KEY=VALUE, e.g. link-ae.epochs=20")
        try:
            parsed = json.loads(value)
        except json.JSONDecodeError:
            parsed = value
        out.setdefault(name, {})[key] = parsed
    return out


def run(args: argparse.Namespace) -> int:
    from linkkb.harness import evaluate
    from linkkb.reasoners.evaluation import EvalConfig

    if args.task == "object-tracking":
        return _tracking(args)
    split_files = args.train or args.test or args.valid
    if split_files and args.data:
        raise DataFormatError("give either --data (split by seed) or --train/--valid/--test, not both")
    data, schema = args.data or None, args.schema
    if uses_kb(args):
        if split_files or args.data:
            raise DataFormatError("give either a KB (--kb DIR or --store sparql --endpoint URL) or data "
                                  "files, not both")
        with open_kb(args, read_only=True) as kb:
            data, schema = kb.dataset(), kb.schema
    reasoners = [r.strip() for r in args.reasoners.split(",") if r.strip()]
    search_roles = None if args.search_roles is None else tuple(r.strip() for r in args.search_roles.split(","))
    if search_roles is not None and len(search_roles) != 2:
        raise DataFormatError(f"--search-roles takes two role names, e.g. room,location; got {args.search_roles!r}")
    config = EvalConfig(reasoners=reasoners, task=args.task, seeds=args.seeds,
                        data=data, schema=schema, queries=args.queries,
                        train=args.train, valid=args.valid, test=args.test,
                        k_max=args.k_max, samples_per_k=args.samples, search_roles=search_roles,  # type: ignore[arg-type]
                        configs=parse_sets(args.set),
                        attention=bool(args.plots), progress=show_progress(args), fit_progress=args.verbose,
                        save_queries=args.save_queries, threads=args.threads, budget_s=args.budget,
                        report=(lambda line: None) if args.quiet else note,
                        on_result=(lambda partial: partial.write_json(args.json)) if args.json else None)
    res = evaluate(config)                  # Ctrl-C returns the runs that finished (res.stopped)
    print(res.report())
    if args.json:
        note(f"wrote {res.write_json(args.json)}")
    if res.stopped == "interrupted":
        return 130
    if args.plots:
        for path in res.plots(args.plots):
            note(f"wrote {path}")
    return 0 if any(r.ok for r in res.reasoners) else 1


def _tracking(args: argparse.Namespace) -> int:
    """``--task object-tracking`` on the temporal household world, one table per seed; the static
    reasoner is the first of ``--reasoners`` when given, else cooccur."""
    from linkkb.ontology.generators.temporal import TemporalHousehold
    from linkkb.reasoners.evaluation.protocol import parse_seeds
    from linkkb.reasoners.evaluation.tracking import evaluate_tracking

    names = [r.strip() for r in args.reasoners.split(",") if r.strip()]
    static = "cooccur" if args.reasoners == DEFAULT_REASONERS else names[0]
    results = [evaluate_tracking(TemporalHousehold(seed), static=static, seed=seed, report=print).as_dict()
               for seed in parse_seeds(args.seeds)]
    if args.json:
        from pathlib import Path

        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0
