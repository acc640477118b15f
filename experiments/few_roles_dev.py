"""Few roles: does link-ae's pair dropout cost it on worlds of six roles, where the paper recipe
(no pair dropout) is ahead? DEV seeds redrawn with the shape of a six-role world (3 object roles,
2 situation roles, class); link-ae, link-ae with less or no pair dropout, and link-ae-paper, one
object split per world and seed (filtered missing-one, realistic rank), ratios to bayes.

    .venv/bin/python experiments/few_roles_dev.py --worlds 0,1,2,3,4,5 --seeds 0
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dev_common import run, table  # noqa: E402

SHAPE = {"n_object_roles": 3, "n_situation_roles": 2}
VARIANTS = [("link-ae", "link-ae", {}), ("ae-nodrop", "link-ae", {"pair_drop": 0.0}),
            ("ae-drop-0.1", "link-ae", {"pair_drop": 0.1}), ("link-ae-paper", "link-ae-paper", {})]

if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="0,1,2,3,4,5")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--out", default="experiments/few-roles-dev")
    a = ap.parse_args()
    res = run(VARIANTS, [int(s) for s in a.worlds.split(",")], [int(s) for s in a.seeds.split(",")], False,
              Path(a.out + ".json"), shape=SHAPE)
    text = (f"last command: experiments/few_roles_dev.py --worlds {a.worlds} --seeds {a.seeds}  (worlds redrawn "
            f"with {SHAPE})\n" + table(res))
    print(text)
    Path(a.out + ".txt").write_text(text + "\n")
