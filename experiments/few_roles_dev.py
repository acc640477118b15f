"""Few roles: does link-ae's pair dropout cost it on worlds of six roles, where the paper recipe
(no pair dropout) is ahead? DEV seeds redrawn with the shape of a six-role world (3 object roles,
2 situation roles, class); link-ae, link-ae without pair dropout, and link-ae-paper, one object
split per world and seed (filtered missing-one, realistic rank), ratios to bayes.

    .venv/bin/python experiments/few_roles_dev.py --worlds 0-5 --seeds 0 --out experiments/few-roles-dev.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dev_common import variant_class  # noqa: E402

SHAPE = {"n_object_roles": 3, "n_situation_roles": 2}
VARIANTS = [("link-ae", "link-ae", {}), ("ae-nodrop", "link-ae", {"pair_drop": 0.0}),
            ("ae-drop-0.1", "link-ae", {"pair_drop": 0.1}), ("link-ae-paper", "link-ae-paper", {})]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="0-5")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--out", default="experiments/few-roles-dev.json")
    args = ap.parse_args()
    from linkkb.ontology.generators.family import generate_world
    from linkkb.reasoners.evaluation import evaluate, parse_seeds

    out = Path(args.out)
    results = json.loads(out.read_text()) if out.exists() else {}
    for s in parse_seeds(args.worlds):
        world = generate_world(s, **SHAPE)
        for seed in parse_seeds(args.seeds):
            key = f"{world.name}/{seed}"
            if key in results:
                continue
            res = evaluate([variant_class(*v) for v in VARIANTS] + ["bayes"], seeds=[seed], data=world.dataset(),
                           threads=1)
            row = {}
            for r in res.reasoners:
                sc = r.runs[0].tasks["missing-one"].overall if r.ok else None
                row[r.name] = {"mrr": sc["mrr"], "nll": sc["nll"], "train_s": r.runs[0].train_seconds} if sc else None
            results[key] = row
            out.write_text(json.dumps(results, indent=1))
            b = row["bayes"]
            print(key, len(world.roles), "roles", " ".join(f"{n}={m['mrr'] / b['mrr']:.3f}/{m['nll'] / b['nll']:.3f}"
                                                         for n, m in row.items() if m and n != "bayes"), flush=True)
    names = [v[0] for v in VARIANTS]
    print("median MRR/bayes, NLL/bayes over", len(results), "runs")
    for n in names:
        rs = [(r[n]["mrr"] / r["bayes"]["mrr"], r[n]["nll"] / r["bayes"]["nll"]) for r in results.values() if r.get(n)]
        print(f"  {n:<14} {statistics.median(x for x, _ in rs):.3f}  {statistics.median(y for _, y in rs):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
