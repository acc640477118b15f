"""DEV question: does the paper's recipe, or class-level training signal, beat the defaults with few objects?

Variants: link-ae and link-ar with their defaults; with class-level examples (``class_level``, the
LINK code's ``augment_class_level``); link-ae with rows weighted by object (``object_weight`` 1);
the paper recipes (``link-ae-paper``, ``link-ar-paper``); logreg as the bar. DEV worlds with few
objects per class (0: 3, 3: 4, 6: 2, 8: 5) and the household world; filtered missing-one,
realistic rank, split and training seeds as given.

    .venv/bin/python experiments/class_level_dev.py --worlds 0,3,6,8 --seeds 0
"""

from __future__ import annotations

from dev_common import dev_main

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
    dev_main("class_level_dev.py", VARIANTS, "0,3,6,8", "experiments/class-level-dev")
