"""DEV question: does choosing capacity and regularisation on validation (the torch base's successive
halving over ``search``) beat the fixed defaults of link-ae and link-ar, within the training budget?

Variants: each network with its defaults; with a 4-candidate grid over width and dropout
(``width``); with a 4-candidate grid over the regularisers of few objects (``reg``: label smoothing
and pair dropout for link-ae, weight decay and dropout for link-ar). Every candidate trains
``first_rung`` (300) steps, the better half twice as long, the winner to its end; the training
seconds include the search.

    .venv/bin/python experiments/capacity_dev.py --worlds 0,3,6,8 --seeds 0
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dev_common import run, table

VARIANTS = [
    ("link-ae", "link-ae", {}),
    ("ae-width", "link-ae", {"search": {"d_model": [64, 128], "dropout": [0.2, 0.4]}}),
    ("ae-reg", "link-ae", {"search": {"label_smoothing": [0.05, 0.2], "pair_drop": [0.2, 0.45]}}),
    ("link-ar", "link-ar", {}),
    ("ar-width", "link-ar", {"search": {"d_model": [64, 128], "dropout": [0.2, 0.4]}}),
    ("ar-reg", "link-ar", {"search": {"weight_decay": [1e-5, 1e-3], "dropout": [0.2, 0.4]}}),
]

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="0,3,6,8")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--no-household", action="store_true")
    ap.add_argument("--variants", default=None, help="comma-separated subset of the variants")
    ap.add_argument("--out", default="experiments/capacity-dev")
    a = ap.parse_args()
    chosen = [v for v in VARIANTS if a.variants is None or v[0] in a.variants.split(",")]
    res = run(chosen, [int(s) for s in a.worlds.split(",")], [int(s) for s in a.seeds.split(",")],
              not a.no_household, Path(a.out + ".json"))
    text = (f"last command: experiments/capacity_dev.py --worlds {a.worlds} --seeds {a.seeds} --variants {a.variants}\n"
            + table(res))
    print(text)
    Path(a.out + ".txt").write_text(text + "\n")
