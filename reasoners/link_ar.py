"""LINK-AR: the autoregressive two-stream transformer of the LINK paper (Liu et al.), XLNet style.

An observation is a set of role:value pairs. For an order pi of its pairs the model factorises

    p({r_i: v_i}) = prod_t p(v_pi(t) | r_pi(t), {r_pi(s): v_pi(s)}_{s < t})

and training maximises the expected log-likelihood over sampled orders, so one network is an
ensemble over all orders and answers a query with any number of knowns.

Two streams, one shared layer (as XLNet):

- content stream: h_i^0 = E_value[v_i] + E_role[r_i], the pair itself; h_i attends to the content of
  positions 1..i, itself included. With one layer (the default, as the tuned LINK-AE) only layer-0
  content is ever read, so the content stream is the token table ``T = E_value + E_role[role(.)]``.
- query stream: g_i^0 = x_query + E_role[r_i] (it knows the role it must predict, not the value);
  g_i attends to the content of positions 1..i-1 only (never its own value), plus a learned start
  slot that every query stream may read, so that the first factor p(v | r) - and a query with no
  knowns - is defined. Output at EVERY position (the first included): logits = E_value FCN(g_i),
  with E_value tied to the input value embedding, so all factors of an observation come from one
  forward pass.

Each factor is a softmax over the values of r_i. For a multi-valued role the factor means "which
further value": values of that role that came earlier in the order are excluded from the softmax
(the same rule as a query's candidates, ``metrics.candidate_mask``).

A query with knowns K and target r puts K first and the target's query stream last; the query stream
sees exactly the set K through a mask over the vocabulary (``torch_util.Block``), and there are no
positional embeddings, so the answer is invariant to the order of the knowns by construction.
``exact_joint``: p(a | K) * p(b | a, K) is the model's own joint for that order (an AR ensemble over
orders is not perfectly order-consistent, but every chain rule it is asked for is a proper joint).
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import torch
from torch import Tensor, nn

from linkkb.ontology import Dataset, Schema

from .simple import class_role_id
from . import cards, configs
from .torch_base import TorchNetwork
from .wrappers import TorchReasoner
from .torch_util import Block, known_mask, minibatches, pad_rows


class LinkARNet(nn.Module):
    """Tied value embedding, role embedding, start slot, one post-norm two-stream layer, FCN."""

    def __init__(self, n_values: int, value_role: np.ndarray, n_roles: int, d_model: int, n_heads: int,
                 d_ff: int, dropout: float, linear: bool = False) -> None:
        super().__init__()
        self.V, self.R = n_values, n_roles
        # optional log-linear path: logits += b + x A, x the multi-hot of the visible pairs
        self.A = nn.Parameter(torch.zeros(n_values, n_values)) if linear else None
        self.b = nn.Parameter(torch.zeros(n_values)) if linear else None
        self.value_emb = nn.Embedding(n_values + 1, d_model)      # row V: x_query; rows < V tied with output
        self.role_emb = nn.Embedding(n_roles + 1, d_model)        # row R: padding positions
        self.start = nn.Parameter(torch.zeros(d_model))           # the start slot's content
        nn.init.normal_(self.start, std=0.02)
        self.block = Block(d_model, n_heads, d_ff, dropout)
        self.fcn = nn.Linear(d_model, d_model)
        self.register_buffer("value_role", torch.from_numpy(value_role.astype(np.int64)), persistent=False)

    def forward(self, visible: Tensor, roles: Tensor, return_attention: bool = False
                ) -> tuple[Tensor, Tensor | None]:
        """``visible`` (B, n, V) bool: the content each query stream may read; ``roles`` (B, n) the
        role each query stream predicts -> logits (B, n, V) (and attention (B, n, V+1))."""
        E_v, E_r = self.value_emb.weight, self.role_emb.weight
        content = E_v[:self.V] + E_r[self.value_role]             # h^0 of every possible pair (V, d)
        g = E_v[self.V] + E_r[roles]                              # g^0 = x_query + x_role   (B, n, d)
        g, att = self.block(g, content, visible, extra=self.start[None, None], return_attention=return_attention)
        logits = self.fcn(g) @ E_v[:self.V].T                     # tied output layer
        if self.A is not None:                                    # + b + x A over what the stream sees
            logits = logits + self.b + visible.float() @ self.A
        return logits, att

    def forward_orders(self, values: Tensor, roles: Tensor, before: Tensor) -> Tensor:
        """Training form of ``forward``: every pair of observations ``values`` (B, n) (padding: any
        id, masked by ``before``) is a query stream that sees the content of the pairs before it in
        its order, ``before[b, i, j]`` (B, n, n) -> logits (B, n, V). Same math as ``forward`` with
        ``visible`` = the values before i; keys are gathered per observation, not over V."""
        E_v, E_r = self.value_emb.weight, self.role_emb.weight
        content = E_v[:self.V] + E_r[self.value_role]
        g = E_v[self.V] + E_r[roles]
        g = self.block.forward_ids(g, content, values, before, extra=self.start[None, None])
        logits = self.fcn(g) @ E_v[:self.V].T
        if self.A is not None:                                    # + b + sum of A over the pairs before i
            logits = logits + self.b + before.float() @ self.A[values]
        return logits


def class_level_rows(data: Dataset, class_role: int) -> list[np.ndarray]:
    """One two-pair row {class: c, r: v} for every class value c and other value v that occur together
    in a training row, in sorted order: the class-level statements (cups are ceramic, cups are in the
    kitchen) as observations of their own, pooled over all of a class's objects and instances."""
    sl = data.schema.role_slice(class_role)
    pairs: set[tuple[int, int]] = set()
    for row in data.rows:
        cls = [int(v) for v in row if sl.start <= v < sl.stop]
        if len(cls) == 1:
            pairs.update((cls[0], int(v)) for v in row if not sl.start <= v < sl.stop)
    return [np.array(sorted(p), dtype=np.int64) for p in sorted(pairs)]


class LinkARNetwork(TorchNetwork):
    """LINK-AR's network and its training: expected log-likelihood over sampled orders."""

    Config = configs.LinkARConfig

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        # padding role R: every value "allowed" so the masked softmax stays finite (loss is masked)
        self._role_values_pad = torch.cat([self._role_values, torch.ones(1, schema.n_values, dtype=torch.bool)])

    def build(self, cfg: dict[str, Any]) -> LinkARNet:
        return LinkARNet(self.schema.n_values, self.schema.value_role, self.schema.n_roles, cfg["d_model"],
                         cfg["n_heads"], cfg["d_ff"], cfg["dropout"], bool(cfg["linear"]))

    # ---- training ---------------------------------------------------------------------------------
    def order_loss(self, net: LinkARNet, values: Tensor, keys: np.ndarray) -> Tensor:
        """Mean negative log-likelihood per pair of observations ``values`` (B, n) padded with -1,
        under the order that sorts ``keys`` (B, n) (one random order per observation)."""
        B, n = values.shape
        valid = values >= 0
        v = values.clamp(min=0)
        roles = torch.where(valid, net.value_role[v], net.R)
        keys = np.where(valid.numpy(), keys, 2.0)                                    # padding goes last
        rank = torch.from_numpy(np.argsort(np.argsort(keys, axis=1), axis=1))
        before = rank[:, None, :] < rank[:, :, None]                                 # [b, i, j]: j precedes i
        logits = net.forward_orders(v, roles, before)                                # (B, n, V)
        # "which further value": a value of the same role that came earlier is not a candidate
        earlier = torch.zeros(B, n, self.schema.n_values, dtype=torch.bool)
        same_role = before & (roles[:, None, :] == roles[:, :, None])              # rare: multi-valued roles
        b_i, i_i, j_i = torch.nonzero(same_role, as_tuple=True)
        earlier[b_i, i_i, v[b_i, j_i]] = True
        cand = self._role_values_pad[roles] & ~earlier
        logp = torch.log_softmax(logits.masked_fill(~cand, float("-inf")), dim=-1)
        nll = -logp.gather(2, v[..., None])[..., 0]
        # partial prediction (XLNet): only the factors in the last ``predict_tail`` of each order,
        # whose contexts are large, are trained (1.0: every factor, the paper)
        n_obs = valid.sum(1, keepdim=True)
        scored = valid & (rank >= torch.floor(n_obs * (1.0 - self._tail)).long())
        return (nll * scored).sum() / scored.sum().clamp(min=1)

    def prepare(self, train: Dataset) -> None:
        rows = list(train.rows)
        if self.config["class_level"]:
            rows += class_level_rows(train, class_role_id(self.schema, "class"))
        self._rows = torch.from_numpy(pad_rows(rows, -1))
        self._lengths = torch.tensor([len(r) for r in rows])

    def batches(self, cfg: dict[str, Any]):
        self._tail = float(cfg["predict_tail"])
        rows, lengths, n = self._rows, self._lengths, len(self._rows)
        n_rows, bs = n * int(cfg["orders_per_epoch"]), int(cfg["batch_size"])   # each observation k times

        def batches(rng: np.random.Generator) -> Iterator[tuple[Tensor, np.ndarray]]:
            for idx in minibatches(n_rows, bs, rng):
                idx_t = torch.from_numpy(idx % n)
                width = max(int(lengths[idx_t].max()), 1)
                yield rows[idx_t, :width], rng.random((len(idx), width))   # the observations, their orders

        def loss(net: LinkARNet, batch: tuple[Tensor, np.ndarray]) -> Tensor:
            return self.order_loss(net, *batch)

        return batches, loss, -(-n_rows // bs)

    # ---- answering --------------------------------------------------------------------------------
    def query_logits(self, net: LinkARNet, known: Tensor, target: Tensor) -> Tensor:
        """The target as the last factor after its knowns: the query stream sees exactly the knowns."""
        return net(known[:, None], target[:, None])[0][:, 0]

    def attention(self, queries) -> np.ndarray:
        """(n, L) attention of the target's query stream over the known pairs, averaged over heads;
        column j belongs to ``queries.known[:, j]`` (padding columns 0); the rest of each row's weight
        is on the start slot."""
        with torch.inference_mode():
            known = known_mask(queries.known, self.schema.n_values)
            _, att = self.net(known[:, None], torch.from_numpy(queries.target)[:, None], return_attention=True)
        return self.known_columns(att[:, 0].double().numpy(), queries)


class LinkAR(TorchReasoner):
    """LINK-AR: the network, calibrated, mixed with its experts (and an ensemble with ``ensemble`` > 1)."""

    card = cards.LINK_AR              # name, description, numpy answerer, settings (configs.LinkARConfig)
    network = LinkARNetwork
    exact_joint = True
    ensembles = True
