"""LINK-AE: the autoencoding transformer of the LINK paper (Liu et al.), as its public code.

An observation is a *set* of role:value pairs. To ask for one role, the model reads the known pairs
plus one query pair whose value is a [MASK] token:

    x_i = E_value[v_i] + E_role[r_i]              known pair i   (no positional embedding: a set)
    x_q = E_value[MASK] + E_role[r_target]        the query pair
    h   = TransformerEncoder_post-norm,ReLU([x_q, x_1, ..., x_n])
    p   = sigmoid(E_value FCN(h_q))               one probability per value; E_value is the SAME
                                                  matrix as the input value embedding (tied)

Training (1-N scoring): every pair of every training observation is masked in turn, examples with
the same masked input are grouped and get all their true values as a multi-hot target. The grouping
key is order-free (the set of remaining values + the masked role), not the mask position (the public
code's pitfall: it splits identical inputs of multi-valued roles). Each epoch also drops every other
known pair of an example with probability ``pair_drop``: the instances of one object share its
object-level pairs, which would otherwise act as an object id (the model then memorises the ~70
training objects instead of the relations), and the smaller contexts are those of known-k queries.
Two optional signals use what is known of an object beyond its instances: ``class_level`` adds,
for every class c and other role r, one example {class: c} -> r whose target is the distribution of
r's values over all training rows of class c (the LINK code's ``augment_class_level``; each such
example weighs ``class_level`` rows), and ``object_weight`` p weighs each row by
(1 / rows of its object) ** p, so an object seen 30 times does not count ten times one seen 3 times.
Both are off by default: on DEV worlds with 2-3 objects per class neither helped
(``experiments/class-level-dev.txt``). Loss (``loss``): "softmax" (default) is cross-entropy over the target role's candidates (values of
that role not known) against the normalised multi-hot target, label-smoothed over the candidates;
"bce" is the paper's binary cross-entropy against ``(1 - ls) * y + 1/|V|`` over all values. Training,
selection and saving are the shared ones of ``torch_base.TorchNetwork``; calibration, the experts
and ensembles are the wrappers of ``wrappers.TorchReasoner`` around it.

``predict`` keeps the target role's candidates and normalises over them. With the softmax loss that
is the softmax of the logits, the distribution the model was trained to give. With "bce" it is the
sigmoid probabilities renormalised (``reasoners.base.normalise_rows``' rule, computed stably as a
softmax of log-sigmoids): the model was trained as independent Bernoullis, so ``sigmoid(z_v)``
estimates P(v is a true value | input); renormalising keeps their ratios, while a softmax of the
logits would use the odds ``p / (1 - p)`` and over-sharpen the distribution. The ranking is the same.

No positional embedding and a set-valued attention mask make the answer invariant to the order of
the known pairs (to float rounding).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

from linkkb.ontology import Dataset, ModelError, Schema

from . import cards, configs
from .torch_base import TorchNetwork
from .wrappers import TorchReasoner
from .simple import class_role_id
from .torch_util import (Block, candidate_softmax_loss, class_level_examples, index_batches, known_mask,
                         masked_examples, masked_tensors, object_weights)

__all__ = ["LinkAE", "LinkAENet", "LinkAENetwork", "masked_examples"]


class LinkAENet(nn.Module):
    """The network: tied value embedding, role embedding, one post-norm layer, FCN at the query."""

    def __init__(self, n_values: int, value_role: np.ndarray, n_roles: int, d_model: int, n_heads: int,
                 d_ff: int, dropout: float, linear: bool = False) -> None:
        super().__init__()
        self.V = n_values
        # optional log-linear path: logits += b + x A, x the multi-hot of the knowns (logreg inside)
        self.A = nn.Parameter(torch.zeros(n_values, n_values)) if linear else None
        self.b = nn.Parameter(torch.zeros(n_values)) if linear else None
        self.value_emb = nn.Embedding(n_values + 1, d_model)      # row V: [MASK]; rows < V tied with output
        self.role_emb = nn.Embedding(n_roles, d_model)
        self.block = Block(d_model, n_heads, d_ff, dropout)
        self.fcn = nn.Linear(d_model, d_model)
        self.register_buffer("value_role", torch.from_numpy(value_role.astype(np.int64)), persistent=False)

    def forward(self, known: Tensor, target: Tensor, return_attention: bool = False
                ) -> tuple[Tensor, Tensor | None]:
        """``known`` (B, V) bool set of known values, ``target`` (B,) role ids -> logits (B, V), and with
        ``return_attention`` the query's attention (B, V+1): V tokens, then the query itself."""
        E_v, E_r = self.value_emb.weight, self.role_emb.weight
        tokens = E_v[:self.V] + E_r[self.value_role]              # input of a known pair, per value (V, d)
        x_q = (E_v[self.V] + E_r[target])[:, None]                # the query pair: [MASK] + its role (B, 1, d)
        h, att = self.block(x_q, tokens, known[:, None], extra=x_q, return_attention=return_attention)
        logits = self.fcn(h[:, 0]) @ E_v[:self.V].T               # p = sigmoid(E_value FCN(h_q)), tied
        if self.A is not None:                                    # + b + x A: each known's own evidence
            logits = logits + self.b + known.float() @ self.A
        return logits, (att[:, 0] if att is not None else None)


class LinkAENetwork(TorchNetwork):
    """LINK-AE's network and its training: 1-N scoring with label smoothing."""

    Config = configs.LinkAEConfig

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        if self.config["loss"] not in ("softmax", "bce"):
            raise ModelError(f"link-ae: loss must be 'softmax' or 'bce', not {self.config['loss']!r}")

    def build(self, cfg: dict[str, Any]) -> LinkAENet:
        return LinkAENet(self.schema.n_values, self.schema.value_role, self.schema.n_roles, cfg["d_model"],
                         cfg["n_heads"], cfg["d_ff"], cfg["dropout"], bool(cfg["linear"]))

    # ---- training ---------------------------------------------------------------------------------
    def prepare(self, train: Dataset) -> None:
        c = self.config
        weights = object_weights(train, float(c["object_weight"])) if c["object_weight"] else None
        known, target, multi_hot = masked_tensors(train, weights)                # (N, V), (N,), (N, V)
        if c["class_level"]:                                                     # + {class: c} -> role r
            extra = class_level_examples(train, class_role_id(self.schema, "class"), float(c["class_level"]))
            known, target, multi_hot = (torch.cat([a, b]) for a, b in zip((known, target, multi_hot), extra))
        self._known, self._target, self._multi_hot = known, target, multi_hot

    def batches(self, cfg: dict[str, Any]):
        known, target, multi_hot, V = self._known, self._target, self._multi_hot, self.schema.n_values
        ls, drop, bs = float(cfg["label_smoothing"]), float(cfg["pair_drop"]), int(cfg["batch_size"])
        role_values = self._role_values

        def loss(net: LinkAENet, idx: Tensor) -> Tensor:
            k = known[idx]
            if drop > 0:                                                 # pair dropout
                k = k & (torch.rand(k.shape) >= drop)
            logits, _ = net(k, target[idx])
            if cfg["loss"] == "softmax":                                 # CE over the target role's candidates
                return candidate_softmax_loss(logits, role_values[target[idx]] & ~k, multi_hot[idx], ls)
            return F.binary_cross_entropy_with_logits(logits, (1.0 - ls) * (multi_hot[idx] > 0) + 1.0 / V)

        return index_batches(len(target), bs), loss, -(-len(target) // bs)

    # ---- answering --------------------------------------------------------------------------------
    def query_logits(self, net: LinkAENet, known: Tensor, target: Tensor) -> Tensor:
        logits, _ = net(known, target)
        # bce: softmax(log sigmoid(z)) over the candidates == the sigmoid scores renormalised
        return logits if self.config["loss"] == "softmax" else F.logsigmoid(logits)

    def attention(self, queries) -> np.ndarray:
        """(n, L) attention of the query position over the known pairs, averaged over heads: column j
        belongs to ``queries.known[:, j]`` (padding columns are 0). The rest of each row's weight
        (1 - row sum) is the query position attending to itself."""
        with torch.inference_mode():
            known = known_mask(queries.known, self.schema.n_values)
            _, att = self.net(known, torch.from_numpy(queries.target), return_attention=True)
        return self.known_columns(att.double().numpy(), queries)


class LinkAE(TorchReasoner):
    """LINK-AE: the network, calibrated, mixed with its experts (and an ensemble with ``ensemble`` > 1)."""

    card = cards.LINK_AE              # name, description, numpy answerer, settings (configs.LinkAEConfig)
    network = LinkAENetwork
    exact_joint = False
    ensembles = True
