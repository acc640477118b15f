"""One card per built-in reasoner: everything said about it before its module is imported.

A card holds a reasoner's name, where its class lives, the line ``linkkb reasoners`` shows, the numpy
answerer of its stored models (if it has one) and the name of its config dataclass in :mod:`.configs`
(imported with the class, not when the registry reads the cards). The class names its card (``card = cards.LINK_AE``) and takes its name, description, answerer and config from
it (``base.Model.__init_subclass__``); ``builtin`` declares the cards to the registry, which imports a
class only when it is used. So each of these facts is written once, and a card is torch-free:
answering with a stored link-ar model reads its card, never ``link_ar.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

_NP = "linkkb.reasoners.numpy_forward:"


@dataclass(frozen=True)
class Card:
    """What the registry and the class share about one reasoner."""

    name: str
    target: str                     # "package.module:Class"
    description: str
    answerer: str = ""              # "package.module:Class" answering its stored models without torch
    config: str = ""                # its settings: a dataclass of :mod:`.configs`, by name (imported with the class)

    def config_class(self) -> type | None:
        """The config dataclass the card names (None: no settings, or the class's own ``default_config``)."""
        if not self.config:
            return None
        from . import configs

        return getattr(configs, self.config)


PRIOR = Card("prior", "linkkb.reasoners.simple:Prior",
             "marginal frequency of each value in training (ignores the knowns)", config="PriorConfig")
COOCCUR = Card("cooccur", "linkkb.reasoners.simple:CoOccur",
               "Co-Occur: P(value | class) counted in training, smoothed; marginal without class",
               config="CoOccurConfig")
RANDOM = Card("random", "linkkb.reasoners.simple:Random", "uniform over the candidates (the chance floor)")
BAYES = Card("bayes", "linkkb.reasoners.bayes:Bayes",
             "Exact Bayes posterior of the built-in household world (the ceiling)")
TUCKER = Card("tucker", "linkkb.reasoners.tucker:TuckER",
              "TuckER on class -> property triples (prior when the class is unknown)",
              _NP + "TuckERAnswers", "TuckERConfig")
TUCKER_PLUS = Card("tucker-plus", "linkkb.reasoners.tucker:TuckERPlus",
                   "TuckER+: TuckER on all role-pair relations, combined over the known pairs",
                   _NP + "TuckERPlusAnswers", "TuckERPlusConfig")
LOGREG = Card("logreg", "linkkb.reasoners.logreg:LogReg",
              "per-role multinomial logistic regression on the multi-hot known pairs (L2 chosen on valid)",
              _NP + "LogRegAnswers", "LogRegConfig")
LCA = Card("lca", "linkkb.reasoners.latent_class:LatentClass",
           "latent-class model: a mixture of independent role distributions fitted by EM (size chosen on valid)",
           config="LatentClassConfig")
LINK_AE = Card("link-ae", "linkkb.reasoners.link_ae:LinkAE",
               "LINK-AE: autoencoding transformer over role:value sets (Liu et al.), tied output, 1-N scoring",
               _NP + "LinkAEAnswers", "LinkAEConfig")
LINK_AR = Card("link-ar", "linkkb.reasoners.link_ar:LinkAR",
               "LINK-AR: autoregressive two-stream transformer over role:value sets (Liu et al.)",
               _NP + "LinkARAnswers", "LinkARConfig")
# the paper recipes check their settings against the network's dataclass; their defaults are the recipe's
LINK_AE_PAPER = Card("link-ae-paper", "linkkb.reasoners.recipes:LinkAEPaper",
                     "LINK-AE with the LINK paper's tuned recipe (d 240, bce, class-level examples, 110 epochs)",
                     _NP + "LinkAEPaperAnswers", "LinkAEConfig")
LINK_AR_PAPER = Card("link-ar-paper", "linkkb.reasoners.recipes:LinkARPaper",
                     "LINK-AR with the LINK paper's tuned LINK-AE recipe (d 240, class-level rows, 110 epochs)",
                     _NP + "LinkARPaperAnswers", "LinkARConfig")
AUTO = Card("auto", "linkkb.reasoners.auto:Auto",
            "chooses among link-ar, link-ae, the paper recipe, logreg, lca and their per-role blend on the data's "
            "own validation objects, within a time budget", config="AutoConfig")
PERSISTENCE = Card("persistence", "linkkb.reasoners.temporal:Persistence",
                   "temporal: per-class situation change and per-role refresh rates, mixed with a static reasoner")

#: the static reasoners (``linkkb_reasoners``) and the temporal ones (``linkkb_temporal_reasoners``)
STATIC = (PRIOR, COOCCUR, RANDOM, BAYES, TUCKER, TUCKER_PLUS, LOGREG, LCA, LINK_AE, LINK_AR,
          LINK_AE_PAPER, LINK_AR_PAPER, AUTO)
TEMPORAL = (PERSISTENCE,)
