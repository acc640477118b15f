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

from dev_common import dev_main

VARIANTS = [
    ("link-ae", "link-ae", {}),
    ("ae-width", "link-ae", {"search": {"d_model": [64, 128], "dropout": [0.2, 0.4]}}),
    ("ae-reg", "link-ae", {"search": {"label_smoothing": [0.05, 0.2], "pair_drop": [0.2, 0.45]}}),
    ("link-ar", "link-ar", {}),
    ("ar-width", "link-ar", {"search": {"d_model": [64, 128], "dropout": [0.2, 0.4]}}),
    ("ar-reg", "link-ar", {"search": {"weight_decay": [1e-5, 1e-3], "dropout": [0.2, 0.4]}}),
]

if __name__ == "__main__":
    dev_main("capacity_dev.py", VARIANTS, "0,3,6,8", "experiments/capacity-dev")
