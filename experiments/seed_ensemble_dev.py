"""DEV question: do K networks of different training seeds, averaged at answer time (``ensemble`` K),
pay in MRR and NLL for their K-fold training time?

The ensemble answers with the mean of its members' log-probabilities over the candidates, then one
temperature per role and the experts, as shipped (``TorchReasoner.answer_logits``).

    .venv/bin/python experiments/seed_ensemble_dev.py --worlds 0,6,3 --seeds 0
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dev_common import run, table

VARIANTS = [
    ("link-ae", "link-ae", {}),
    ("ae-x2", "link-ae", {"ensemble": 2}),
    ("ae-x3", "link-ae", {"ensemble": 3}),
    ("link-ar", "link-ar", {}),
    ("ar-x2", "link-ar", {"ensemble": 2}),
]

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="0,6,3")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--no-household", action="store_true")
    ap.add_argument("--variants", default=None, help="comma-separated subset of the variants")
    ap.add_argument("--out", default="experiments/seed-ensemble-dev")
    a = ap.parse_args()
    chosen = [v for v in VARIANTS if a.variants is None or v[0] in a.variants.split(",")]
    res = run(chosen, [int(s) for s in a.worlds.split(",")], [int(s) for s in a.seeds.split(",")],
              not a.no_household, Path(a.out + ".json"))
    text = (f"last command: experiments/seed_ensemble_dev.py --worlds {a.worlds} --seeds {a.seeds} --variants {a.variants}\n"
            + table(res))
    print(text)
    Path(a.out + ".txt").write_text(text + "\n")
