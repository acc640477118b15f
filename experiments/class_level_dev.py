"""DEV question: does the paper's recipe, or class-level training signal, beat the defaults with few objects?

Variants: link-ae and link-ar with their defaults; with class-level examples (``class_level``, the
LINK code's ``augment_class_level``); link-ae with rows weighted by object (``object_weight`` 1);
the paper recipes (``link-ae-paper``, ``link-ar-paper``); logreg as the bar. DEV worlds with few
objects per class (0: 3, 3: 4, 6: 2, 8: 5) and the household world; filtered missing-one,
realistic rank, split and training seeds as given.

    .venv/bin/python experiments/class_level_dev.py --worlds 0,3,6,8 --seeds 0
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dev_common import run, table

VARIANTS = [
    ("link-ae", "link-ae", {}),
    ("ae+class", "link-ae", {"class_level": 1.0}),
    ("ae+objw", "link-ae", {"object_weight": 1.0}),
    ("link-ae-paper", "link-ae-paper", {}),
    ("link-ar", "link-ar", {}),
    ("ar+class", "link-ar", {"class_level": 1.0}),
    ("link-ar-paper", "link-ar-paper", {}),
    ("logreg", "logreg", {}),
]

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="0,3,6,8")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--no-household", action="store_true")
    ap.add_argument("--variants", default=None, help="comma-separated subset of the variants")
    ap.add_argument("--out", default="experiments/class-level-dev")
    a = ap.parse_args()
    chosen = [v for v in VARIANTS if a.variants is None or v[0] in a.variants.split(",")]
    res = run(chosen, [int(s) for s in a.worlds.split(",")], [int(s) for s in a.seeds.split(",")],
              not a.no_household, Path(a.out + ".json"))
    text = (f"last command: experiments/class_level_dev.py --worlds {a.worlds} --seeds {a.seeds} --variants {a.variants}\n"
            + table(res))
    print(text)
    Path(a.out + ".txt").write_text(text + "\n")
