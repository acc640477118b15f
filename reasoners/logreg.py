"""logreg: per-role multinomial logistic regression on the multi-hot known pairs.

The simple bar every learned reasoner must clear. With ``x`` the multi-hot vector of the known value
ids (V) and the target role ``t``:

    p(v | K, t) = softmax over the candidates of t ( b_v + sum_{k in K} A[k, v] )

One (V, V) matrix ``A`` holds every role's weights: the logit of a value ``v`` only ever competes with
values of its own role, so column block ``A[:, values of t]`` is exactly role t's weight matrix. It is
trained on the same 1-N missing-one examples as LINK-AE (every pair of every training observation
masked in turn, identical inputs grouped, multi-hot targets), with the mean cross-entropy over the
candidates plus ``l2 * ||A||^2``. ``l2`` is chosen on the validation MRR from ``search`` (successive
halving in ``torch_base``); the loop, the seeding and the per-role temperatures are the shared ones.

It is log-linear: each known adds its own evidence, so it is strong wherever the target depends on
the knowns one at a time (naive-Bayes-like worlds) and blind to interactions such as xor.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

from linkkb.ontology import Dataset

from . import cards, configs
from .torch_base import TorchNetwork
from .wrappers import TorchReasoner
from .torch_util import candidate_softmax_loss, index_batches, masked_tensors


class LogRegNet(nn.Module):
    """logits = b + x A  (x: multi-hot of the knowns)."""

    def __init__(self, n_values: int) -> None:
        super().__init__()
        self.A = nn.Parameter(torch.zeros(n_values, n_values))
        self.b = nn.Parameter(torch.zeros(n_values))

    def forward(self, known: Tensor) -> Tensor:
        return self.b + known.float() @ self.A


class LogRegNetwork(TorchNetwork):
    """Per-role multinomial logistic regression on the multi-hot knowns and its training."""

    Config = configs.LogRegConfig

    def build(self, cfg: dict[str, Any]) -> LogRegNet:
        return LogRegNet(self.schema.n_values)

    def prepare(self, train: Dataset) -> None:
        self._known, self._target, self._multi_hot = masked_tensors(train)     # (N, V), (N,), (N, V)

    def batches(self, cfg: dict[str, Any]):
        known, target, multi_hot = self._known, self._target, self._multi_hot
        l2, ls, bs = float(cfg["l2"]), float(cfg["label_smoothing"]), int(cfg["batch_size"])
        role_values = self._role_values

        def loss(net: LogRegNet, idx: Tensor) -> Tensor:
            k = known[idx]
            ce = candidate_softmax_loss(net(k), role_values[target[idx]] & ~k, multi_hot[idx], ls)
            return ce + l2 * (net.A ** 2).sum()

        return index_batches(len(target), bs), loss, -(-len(target) // bs)

    def query_logits(self, net: LogRegNet, known: Tensor, target: Tensor) -> Tensor:
        return net(known)


class LogReg(TorchReasoner):
    """Per-role multinomial logistic regression, L2 chosen on validation, calibrated (and with experts
    where ``expert`` says)."""

    card = cards.LOGREG               # name, description, numpy answerer, settings (configs.LogRegConfig)
    network = LogRegNetwork
