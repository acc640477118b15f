"""DEV only: does ``auto`` choose and blend better when every training object is validated once?

With one split, ``auto`` chooses and fits its blend weights on the ~15% of objects held out for
validation: on a small KB a dozen objects, so the choice and the per-role weights are noisy, and
those objects never train. With ``folds`` K > 1 it cuts the training and validation objects into K
folds by object; each candidate is fitted K times (each fold validating once), the validation table
and the blend weights come from the pooled out-of-fold answers of every object, and the stored
answer is the mean of each chosen member's K fold models. It costs K times the training.

Per DEV world (split seed 0; missing-one, filtered, realistic rank; MRR and NLL as ratios to the
exact posterior ``bayes``): ``auto`` with folds 1 and 3, its choice and training seconds.

    .venv/bin/python experiments/auto_folds_dev.py --generators family,products --worlds 0-4
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dev_common import TestSplit, both_constructions_main  # noqa: E402

FOLDS = (1, 3)


def run_world(world: Any, seed: int) -> dict[str, Any]:
    import torch

    from linkkb.reasoners.auto import Auto

    torch.set_num_threads(1)
    split = TestSplit(world, seed)
    out: dict[str, Any] = {"bayes": split.bayes}
    for k in FOLDS:
        t0 = time.perf_counter()
        auto = Auto(world.schema, threads=1, folds=k).fit(split.train, split.valid, seed=seed)
        out[f"folds-{k}"] = {**split.score(auto), "choice": auto.fit_info["choice"],
                             "train_s": round(time.perf_counter() - t0, 1)}
    return out


def table(res: dict[str, Any]) -> str:
    lines = []
    for gen in ("family", "products"):
        worlds = [w for w in res["worlds"] if res["worlds"][w]["generator"] == gen]
        if not worlds:
            continue
        lines.append(f"{gen}: DEV {', '.join(worlds)}, split seed {res['seed']}; auto's test answers, ratios to bayes")
        for k in FOLDS:
            r = [res["worlds"][w][f"folds-{k}"] for w in worlds]
            b = [res["worlds"][w]["bayes"] for w in worlds]
            mrr = [x["mrr"] / y["mrr"] for x, y in zip(r, b)]
            nll = [x["nll"] / y["nll"] for x, y in zip(r, b)]
            lines.append(f"  folds {k}: MRR/b " + " ".join(f"{x:.3f}" for x in mrr) + f"  median {statistics.median(mrr):.3f}"
                         + " | NLL/b " + " ".join(f"{x:.3f}" for x in nll) + f"  median {statistics.median(nll):.3f}"
                         + f" | train {statistics.mean(x['train_s'] for x in r):.0f} s | choices "
                         + ",".join(x["choice"] for x in r))
    return "\n".join(lines)


if __name__ == "__main__":
    both_constructions_main("auto_folds_dev.py", run_world, table, "experiments/auto-folds-dev")
