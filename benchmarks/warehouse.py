"""The warehouse domain (``ontology/warehouse.ttl``, data ``ontology/data/warehouse.jsonl``): missing-one
MRR and object search over (zone, slot), per reasoner, next to the exact posterior (``bayes``).

Protocol: the harness's (``linkkb evaluate``): object-level 70/15/15 train/valid/test split made with
each seed (which also seeds training and sampling), filtered setting, realistic rank; object search
ranks (zone, slot) pairs, the schema's search targets. Prints the harness's tables and writes its
results JSON without the per-query ranks (the metrics per seed, role and mode; the machine).

    .venv/bin/python benchmarks/warehouse.py --seeds 0-2 --threads 1 \\
        --json docs/results/warehouse.json > docs/results/warehouse.txt
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

DEFAULT_REASONERS = "prior,cooccur,logreg,tucker,link-ar,bayes"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reasoners", default=DEFAULT_REASONERS)
    ap.add_argument("--seeds", default="0-2")
    ap.add_argument("--threads", type=int, default=1, help="torch / BLAS threads (default 1)")
    ap.add_argument("--json", type=Path, default=None, help="write the results JSON here")
    args = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", str(args.threads))

    from linkkb.ontology import Dataset, load_schema
    from linkkb.ontology.generators.warehouse import load_observations
    from linkkb.reasoners.evaluation import evaluate

    data = Dataset.from_observations(load_schema("warehouse"), load_observations(), name="warehouse")
    res = evaluate([r.strip() for r in args.reasoners.split(",")], data=data, seeds=args.seeds,
                   task="missing-one,object-search", threads=args.threads, progress=sys.stderr.isatty())
    print(f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores (shared), "
          f"torch threads {args.threads}")
    print(res.report())
    if args.json is not None:
        data = strip_queries(res.to_json())
        data["machine"] = {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                           "torch_threads": args.threads, "note": "shared, busy VM"}
        args.json.write_text(json.dumps(data, indent=1) + "\n")
    return 0


def strip_queries(data):
    """The results JSON without its per-query arrays (``queries``), which the report does not read."""
    if isinstance(data, dict):
        return {k: strip_queries(v) for k, v in data.items() if k != "queries"}
    if isinstance(data, list):
        return [strip_queries(v) for v in data]
    return data


if __name__ == "__main__":
    raise SystemExit(main())
