"""DEV question: do K networks of different training seeds, averaged at answer time (``ensemble`` K),
pay in MRR and NLL for their K-fold training time?

The ensemble answers with the mean of its members' log-probabilities over the candidates, then one
temperature per role and the experts, as shipped (``TorchReasoner.answer_logits``).

    .venv/bin/python experiments/seed_ensemble_dev.py --worlds 0,6,3 --seeds 0
"""

from __future__ import annotations

from dev_common import dev_main

VARIANTS = [
    ("link-ae", "link-ae", {}),
    ("ae-x2", "link-ae", {"ensemble": 2}),
    ("ae-x3", "link-ae", {"ensemble": 3}),
    ("link-ar", "link-ar", {}),
    ("ar-x2", "link-ar", {"ensemble": 2}),
]

if __name__ == "__main__":
    dev_main("seed_ensemble_dev.py", VARIANTS, "0,6,3", "experiments/seed-ensemble-dev")
