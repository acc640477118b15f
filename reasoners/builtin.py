"""linkkb's own reasoners, registered through the ``linkkb.reasoners`` entry point like any plugin.

They are *declared* here (name -> ``"module:Class"`` and the line ``linkkb reasoners`` shows), not
imported: the registry imports a reasoner's module the first time that reasoner is used, so
``linkkb ask --reasoner cooccur`` never imports torch. A module that fails to import (say torch is
missing) is reported as broken when its reasoner is used or listed; the others keep working.
"""

from __future__ import annotations

from .hookspec import hookimpl
from .registry import LazyReasoner

#: name -> (module:Class, one-line description). Add a built-in reasoner with one line here.
REASONERS = {
    "prior": ("linkkb.reasoners.simple:Prior", "marginal frequency of each value in training (ignores the knowns)"),
    "cooccur": ("linkkb.reasoners.simple:CoOccur",
                "Co-Occur: P(value | class) counted in training, smoothed; marginal without class"),
    "random": ("linkkb.reasoners.simple:Random", "uniform over the candidates (the chance floor)"),
    "bayes": ("linkkb.reasoners.bayes:Bayes", "Exact Bayes posterior of the built-in household world (the ceiling)"),
    "tucker": ("linkkb.reasoners.tucker:TuckER", "TuckER on class -> property triples (prior when the class is unknown)"),
    "tucker-plus": ("linkkb.reasoners.tucker:TuckERPlus",
                    "TuckER+: TuckER on all role-pair relations, combined over the known pairs"),
    "logreg": ("linkkb.reasoners.logreg:LogReg",
               "per-role multinomial logistic regression on the multi-hot known pairs (L2 chosen on valid)"),
    "lca": ("linkkb.reasoners.latent_class:LatentClass",
            "latent-class model: a mixture of independent role distributions fitted by EM (size chosen on valid)"),
    "link-ae": ("linkkb.reasoners.link_ae:LinkAE",
                "LINK-AE: autoencoding transformer over role:value sets (Liu et al.), tied output, 1-N scoring"),
    "link-ar": ("linkkb.reasoners.link_ar:LinkAR",
                "LINK-AR: autoregressive two-stream transformer over role:value sets (Liu et al.)"),
    "link-ae-paper": ("linkkb.reasoners.recipes:LinkAEPaper", "LINK-AE trained with the LINK paper's tuned recipe"),
    "link-ar-paper": ("linkkb.reasoners.recipes:LinkARPaper", "LINK-AR trained with the LINK paper's tuned recipe"),
    "auto": ("linkkb.reasoners.auto:Auto",
             "chooses link-ar, link-ae, the paper recipe, logreg, lca or their per-role blend on the data's own "
             "validation objects, within a time budget"),
}

#: the temporal reasoners (``linkkb_temporal_reasoners``): they learn from object histories
TEMPORAL = {
    "persistence": ("linkkb.reasoners.temporal:Persistence",
                    "temporal: how each role of each class persists between sightings, over a static reasoner"),
}


#: name -> module:Class of the numpy answerer of its stored models (answers without importing torch)
ANSWERERS = {
    "link-ae": "linkkb.reasoners.numpy_forward:LinkAEAnswers",
    "link-ar": "linkkb.reasoners.numpy_forward:LinkARAnswers",
    "logreg": "linkkb.reasoners.numpy_forward:LogRegAnswers",
    "tucker": "linkkb.reasoners.numpy_forward:TuckERAnswers",
    "tucker-plus": "linkkb.reasoners.numpy_forward:TuckERPlusAnswers",
    "link-ae-paper": "linkkb.reasoners.numpy_forward:LinkAEPaperAnswers",
    "link-ar-paper": "linkkb.reasoners.numpy_forward:LinkARPaperAnswers",
}


@hookimpl
def linkkb_reasoners() -> list:
    """The built-in reasoners as lazy declarations (see :class:`linkkb.reasoners.registry.LazyReasoner`)."""
    return [LazyReasoner(name, target, description, answerer=ANSWERERS.get(name, ""))
            for name, (target, description) in REASONERS.items()]


@hookimpl
def linkkb_temporal_reasoners() -> list:
    """The built-in temporal reasoners, declared the same way."""
    return [LazyReasoner(name, target, description) for name, (target, description) in TEMPORAL.items()]
