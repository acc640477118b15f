"""Near-deterministic worlds: is the paper recipe ahead of link-ae where bayes' NLL is lowest, and
which of link-ae's regularisers (experts, label smoothing, pair dropout) costs it there? DEV worlds
4 and 8 (bayes NLL 0.43 and 0.50, the lowest of DEV), one object split per world and seed (filtered
missing-one, realistic rank), ratios to bayes.

    .venv/bin/python experiments/deterministic_dev.py --worlds 4,8 --seeds 0,1,2
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dev_common import dev_main  # noqa: E402

VARIANTS = [("link-ae", "link-ae", {}), ("ae-noexpert", "link-ae", {"expert": False}),
            ("ae-nosmooth", "link-ae", {"label_smoothing": 0.0}), ("ae-nodrop", "link-ae", {"pair_drop": 0.0}),
            ("link-ae-paper", "link-ae-paper", {})]

if __name__ == "__main__":
    dev_main("deterministic_dev.py", VARIANTS, "4,8", "experiments/deterministic-dev", seeds="0,1,2", household=False)
