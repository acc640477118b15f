"""The built-in reasoners' settings, one typed dataclass each with its defaults in view (nanoGPT's
``GPTConfig`` style).

A reasoner class names its dataclass (through its card, :mod:`linkkb.reasoners.cards`), and
``Model`` derives ``default_config()`` from it and checks every config it is given against it: an
unknown key is refused with the nearest valid name, a value of the wrong type in one line. The
config a model keeps and saves stays the plain JSON dict (``asdict`` of the dataclass, the chosen
search values written in), so stored model folders load as before. The network settings are
torch-free so that a stored model's config can be read and checked without importing torch.

The reasons behind the values are one line each; the measurements are in docs/results/.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .loop_config import LoopConfig


@dataclass
class PriorConfig:
    """prior's settings."""

    alpha: float = 1.0              # add-alpha smoothing of the counts


@dataclass
class CoOccurConfig(PriorConfig):
    """cooccur's settings."""

    class_role: str = "class"       # the role whose value the counts are conditioned on


@dataclass
class LatentClassConfig:
    """lca's settings."""

    components: int = 16
    alpha: float = 0.5              # symmetric Dirichlet on each role's table
    search: dict[str, list] = field(default_factory=lambda: {     # chosen on the validation NLL
        "components": [8, 16, 32, 64, 128], "alpha": [0.1, 0.5]})
    restarts: int = 3
    max_iter: int = 200
    tol: float = 1e-6
    combine: str = "average"        # of the restarts: "best" likelihood, or "average" (one mixture of all)


@dataclass
class LogRegConfig(LoopConfig):
    """logreg's settings: the loop's, with its own learning rate, batch and L2 search."""

    lr: float = 0.01
    batch_size: int = 512
    search: dict[str, list] = field(default_factory=lambda: {"l2": [1e-7, 1e-6, 1e-5, 1e-4]})  # on valid MRR
    first_rung: int = 200
    label_smoothing: float = 0.0
    l2: float = 1e-4                # L2 on ||A||^2 (the value ``search`` chooses)


@dataclass
class LinkNetConfig(LoopConfig):
    """What LINK-AE and LINK-AR share: the width of the one post-norm layer and the experts."""

    n_heads: int = 8
    d_model: int = 128              # smaller than the paper's: memorises objects less
    d_ff: int = 256
    dropout: float = 0.3
    linear: bool = False            # add a log-linear path (b + x A) to the logits
    class_level: float = 0.0        # LINK's augment_class_level (AE: the weight of each example; AR: > 0 adds rows)
    expert: "str | bool" = "lca+logreg"   # experts mixed in, weights on valid NLL (experts.py; chosen on DEV)


@dataclass
class LinkAEConfig(LinkNetConfig):
    """link-ae's settings (link-ae-paper: these with the paper recipe's values, ``recipes.RECIPES``)."""

    weight_decay: float = 4e-6
    ema: float = 0.98               # validate and keep averaged weights: 15 valid objects are noisy
    # length in steps, not epochs: ~25 epochs of the household world (~80 steps an epoch)
    max_steps: int = 2000
    eval_steps: int = 80
    patience: int = 4
    label_smoothing: float = 0.1
    pair_drop: float = 0.3          # drop other knowns in training: breaks the object fingerprint
    loss: str = "softmax"           # "softmax": CE over the target role's candidates; "bce": the paper's
    object_weight: float = 0.0      # rows weigh (1 / rows of their object) ** this (1: every object alike)


@dataclass
class LinkARConfig(LinkNetConfig):
    """link-ar's settings (link-ar-paper: these with the paper recipe's values)."""

    lr: float = 2e-3
    weight_decay: float = 1e-4      # measured better than 0.1 / 4e-6
    batch_size: int = 128
    ema: float = 0.95               # validate and keep averaged weights: 15 valid objects are noisy
    # length in steps (household: ~16 steps an epoch); 320 steps undertrained a DEV world
    max_steps: int = 1000
    eval_steps: int = 16
    patience: int = 8
    orders_per_epoch: int = 2       # each observation is seen under that many random orders an epoch
    # train the factors of the last this fraction of each order; 0.5 (XLNet's partial prediction)
    # learns faster, but leaves small contexts untrained
    predict_tail: float = 1.0


@dataclass
class TuckERCoreConfig:
    """The TuckER core's own settings (also :func:`linkkb.reasoners.tucker.train_triples`' defaults)."""

    d_e: int = 32                   # LINK-sized graphs: d 32/16 as good as 64/32, 3x cheaper
    d_r: int = 16
    input_dropout: float = 0.0
    hidden_dropout1: float = 0.0
    hidden_dropout2: float = 0.0
    label_smoothing: float = 0.1
    lr: float = 0.03                # few batches an epoch: the paper's 5e-4 undertrains
    batch_size: int = 128


@dataclass
class TuckERBaseConfig(TuckERCoreConfig, LoopConfig):
    """The loop's settings with the core's (its lr and batch size win), and the reasoners' own."""

    # validate every 100 steps: every 10 made patience 5 stop TuckER+ after ~50 steps, undertrained
    max_steps: int = 20000
    eval_steps: int = 100
    patience: int = 5
    targets: str = "frequency"      # soft 1-N targets P(tail | head, rel): counts matter with noise
    alpha: float = 1.0              # add-alpha smoothing of the prior fallback


@dataclass
class TuckERConfig(TuckERBaseConfig):
    """tucker's settings."""

    class_role: str = "class"


@dataclass
class TuckERPlusConfig(TuckERBaseConfig):
    """tucker-plus's settings."""

    combine: str = "product"        # weighted product of experts; "average": the paper's rule
    combine_l2: float = 1e-3        # pull of the combination weights towards 0 (no evidence)
    combine_steps: int = 300        # full-batch Adam steps fitting the weights



@dataclass
class AutoConfig:
    """auto's settings (``linkkb.reasoners.auto``: what each means and how the budget is judged)."""

    # the candidates, fitted cheapest first; the networks' defaults bring lca and logreg in
    candidates: str = "lca,logreg,link-ar,link-ae,link-ae-paper"
    budget: float = 3.0             # a multiple of link-ar's training time (per fold); 0: no limit
    budget_s: float = 0.0           # an absolute cap in seconds (per fold); 0: none
    tolerance: float = 0.002        # the blend wins within this validation MRR of the best, if its NLL is lower
    # K > 1: every training and validation object validates once, K fits each; 0: 3 on a small KB
    folds: int = 0
    threads: int = 1
    overrides: dict = field(default_factory=dict)   # candidate -> config keys of its own
    members: list | None = None     # written by fit: the chosen members' names and configs
