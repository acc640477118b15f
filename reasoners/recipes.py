"""Named training recipes of the LINK networks: the paper's own configuration as a reasoner.

``link-ae-paper`` is LINK-AE trained as the public LINK code's tuned configuration trains it
(wliu88/LINK, ``configs/transformer/*augment_class_level_tuned.yaml``): embedding 240, 4 heads,
feed-forward 180, one layer, dropout 0.2, binary cross-entropy against ``0.9 y + 1/|V|`` (label
smoothing 0.1), Adam with learning rate 5e-4 and weight decay 4e-6, batch 128, gradient norm clipped
at 1.0, 110 epochs, class-level examples added (``augment_class_level``), no pair dropout, no
averaged weights and no experts. ``link-ar-paper`` is the same recipe on LINK-AR (whose paper
configuration is not public): the same width, dropout and optimiser, 110 epochs, one random order per
observation an epoch, class-level rows ({class, value} pairs) added, no experts.

Two things differ from the public code, both for the protocol's sake: the weights kept are the best
of validations every 10 epochs (the code keeps the last), stopping after 30 epochs without
improvement; and the temperature per role is fitted on validation as for every torch reasoner
(ranks are unchanged; the probabilities are written back as uncertain facts).

Each recipe is also a preset: ``recipe_config("link-ae", "paper")`` is the config dict, so
``linkkb train --reasoner link-ae --set ...`` can reproduce it key by key, and
``linkkb train --reasoner link-ae-paper`` selects it by name (registered in ``builtin``).
"""

from __future__ import annotations

from typing import Any

from linkkb.ontology import ModelError

from . import cards
from .link_ae import LinkAE
from .link_ar import LinkAR

#: the public LINK code's tuned transformer configuration, in linkkb's config keys
PAPER_COMMON: dict[str, Any] = {
    "d_model": 240, "n_heads": 4, "d_ff": 180, "dropout": 0.2,
    "lr": 5e-4, "weight_decay": 4e-6, "batch_size": 128, "grad_clip": 1.0,
    "epochs": 110, "max_steps": 1_000_000,          # the length is the 110 epochs
    "ema": 0.0, "expert": False, "search": {}, "linear": False,
    "eval_epochs": 10, "patience": 3,               # validate every 10 epochs, stop after 30 flat ones
}

RECIPES: dict[str, dict[str, dict[str, Any]]] = {
    "link-ae": {"paper": {**PAPER_COMMON, "label_smoothing": 0.1, "loss": "bce", "pair_drop": 0.0,
                          "class_level": 1.0, "object_weight": 0.0}},
    "link-ar": {"paper": {**PAPER_COMMON, "orders_per_epoch": 1, "predict_tail": 1.0, "class_level": 1.0}},
}

def recipe_config(reasoner: str, recipe: str) -> dict[str, Any]:
    """The config overrides of ``recipe`` for ``reasoner`` ("link-ae" or "link-ar"). Raises
    ModelError naming the known recipes when there is no such one."""
    known = RECIPES.get(reasoner, {})
    if recipe not in known:
        raise ModelError(f"no recipe {recipe!r} for {reasoner!r}; known: "
                         + ", ".join(f"{r}/{n}" for r, d in RECIPES.items() for n in d))
    return dict(known[recipe])


class PaperRecipe:
    """Mixed into a reasoner class (``base``): its defaults with its ``paper`` recipe (``RECIPES``)."""

    base: Any

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {**cls.base.default_config(), **recipe_config(cls.base.name, "paper")}


class LinkAEPaper(PaperRecipe, LinkAE):
    """LINK-AE trained with the public LINK code's tuned configuration."""

    card, base = cards.LINK_AE_PAPER, LinkAE


class LinkARPaper(PaperRecipe, LinkAR):
    """LINK-AR trained with the LINK-AE paper recipe's width, regularisation and optimiser."""

    card, base = cards.LINK_AR_PAPER, LinkAR
