"""Near-deterministic worlds: is the paper recipe ahead of link-ae where bayes' NLL is lowest, and
which of link-ae's regularisers (experts, label smoothing, pair dropout) costs it there? DEV worlds
4 and 8 (bayes NLL 0.43 and 0.50, the lowest of DEV), one object split per world and seed (filtered
missing-one, realistic rank), ratios to bayes.

    .venv/bin/python experiments/deterministic_dev.py --worlds 4,8 --seeds 0-2 --out experiments/deterministic-dev.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dev_common import variant_class  # noqa: E402

VARIANTS = [("link-ae", "link-ae", {}), ("ae-noexpert", "link-ae", {"expert": False}),
            ("ae-nosmooth", "link-ae", {"label_smoothing": 0.0}), ("ae-nodrop", "link-ae", {"pair_drop": 0.0}),
            ("link-ae-paper", "link-ae-paper", {})]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="4,8")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--out", default="experiments/deterministic-dev.json")
    args = ap.parse_args()
    from linkkb.ontology.generators.family import generate_world
    from linkkb.reasoners.evaluation import evaluate, parse_seeds

    out = Path(args.out)
    for s in parse_seeds(args.worlds):
        world = generate_world(s)
        for seed in parse_seeds(args.seeds):
            results = json.loads(out.read_text()) if out.exists() else {}
            key = f"{world.name}/{seed}"
            if key in results:
                continue
            res = evaluate([variant_class(*v) for v in VARIANTS] + ["bayes"], seeds=[seed], data=world.dataset(),
                           threads=1)
            row = {r.name: ({"mrr": r.runs[0].tasks["missing-one"].overall["mrr"],
                             "nll": r.runs[0].tasks["missing-one"].overall["nll"],
                             "train_s": r.runs[0].train_seconds} if r.ok else None) for r in res.reasoners}
            results = json.loads(out.read_text()) if out.exists() else {}
            results[key] = row
            out.write_text(json.dumps(results, indent=1))
            b = row["bayes"]
            print(key, " ".join(f"{n}={m['mrr'] / b['mrr']:.3f}/{m['nll'] / b['nll']:.3f}"
                                for n, m in row.items() if m and n != "bayes"), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
