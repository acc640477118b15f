"""Few roles: does link-ae's pair dropout cost it on worlds of six roles, where the paper recipe
(no pair dropout) is ahead? DEV seeds redrawn with the shape of a six-role world (3 object roles,
2 situation roles, class); link-ae, link-ae with less or no pair dropout, and link-ae-paper, one
object split per world and seed (filtered missing-one, realistic rank), ratios to bayes.

    .venv/bin/python experiments/few_roles_dev.py --worlds 0,1,2,3,4,5 --seeds 0
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dev_common import dev_main  # noqa: E402

SHAPE = {"n_object_roles": 3, "n_situation_roles": 2}
VARIANTS = [("link-ae", "link-ae", {}), ("ae-nodrop", "link-ae", {"pair_drop": 0.0}),
            ("ae-drop-0.1", "link-ae", {"pair_drop": 0.1}), ("link-ae-paper", "link-ae-paper", {})]

if __name__ == "__main__":
    dev_main("few_roles_dev.py", VARIANTS, "0,1,2,3,4,5", "experiments/few-roles-dev", household=False, shape=SHAPE)
