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

from typing import Any, Callable, Iterator

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

from linkkb.ontology import Dataset, QueryBatch, Schema

from .base import Reasoner
from .torch_util import (Block, fit_loop, known_mask, load_module_state, minibatches, missing_one_eval,
                         module_state, pad_rows, seed_all, split_off_valid)


class LinkARNet(nn.Module):
    """Tied value embedding, role embedding, start slot, one post-norm two-stream layer, FCN."""

    def __init__(self, n_values: int, value_role: np.ndarray, n_roles: int, d_model: int, n_heads: int,
                 d_ff: int, dropout: float) -> None:
        super().__init__()
        self.V, self.R = n_values, n_roles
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
        return self.fcn(g) @ E_v[:self.V].T, att                  # tied output layer

    def forward_orders(self, values: Tensor, roles: Tensor, before: Tensor) -> Tensor:
        """Training form of ``forward``: every pair of observations ``values`` (B, n) (padding: any
        id, masked by ``before``) is a query stream that sees the content of the pairs before it in
        its order, ``before[b, i, j]`` (B, n, n) -> logits (B, n, V). Same math as ``forward`` with
        ``visible`` = the values before i; keys are gathered per observation, not over V."""
        E_v, E_r = self.value_emb.weight, self.role_emb.weight
        content = E_v[:self.V] + E_r[self.value_role]
        g = E_v[self.V] + E_r[roles]
        g = self.block.forward_ids(g, content, values, before, extra=self.start[None, None])
        return self.fcn(g) @ E_v[:self.V].T


class LinkAR(Reasoner):
    """LINK-AR: two-stream autoregressive transformer; expected log-likelihood over sampled orders."""

    name = "link-ar"
    description = "LINK-AR: autoregressive two-stream transformer over role:value sets (Liu et al.)"
    exact_joint = True

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        # Measured on the household world, missing-one, 1 torch thread, valid split for selection
        # (the old defaults, d 240, d_ff 512, lr 1e-3, 100 epochs, patience 10, ran ~100 s):
        # - d_model 128, d_ff 256 (was 240 / 512): the smaller layer memorises the ~70 training
        #   objects less; seed 0 valid 0.843 vs 0.833, test ratio to bayes 0.951 vs 0.931, and
        #   ~1/3 cheaper epochs.
        # - ema 0.95: validate and keep an exponential moving average of the weights. The raw
        #   validation curve jumps by +-0.02 per epoch (15 objects), so early stopping picked noisy
        #   peaks; the averaged curve is smooth (seeds 0/1 valid 0.837/0.827 vs 0.838/0.812, test
        #   ratio 0.962/0.951 vs 0.943/0.925 without it, at lr 2e-3).
        # - lr 2e-3, epochs 20, patience 4: the averaged curve plateaus by epoch ~15, so 20 epochs
        #   cap the fit at ~30 s on one thread.
        # - dropout 0.3 + weight decay 1e-4 (earlier measurement: test MRR 0.817 vs 0.793 with
        #   dropout 0.1 + 4e-6).
        # orders_per_epoch: each observation is seen under that many random orders per epoch.
        return {"n_heads": 8, "d_model": 128, "d_ff": 256, "dropout": 0.3, "lr": 2e-3,
                "weight_decay": 1e-4, "batch_size": 128, "epochs": 20, "patience": 4,
                "orders_per_epoch": 2, "ema": 0.95}

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        self.net = self._build()
        self.net.eval()
        R = schema.n_roles
        role_values = schema.value_role[None, :] == np.arange(R)[:, None]                  # (R, V)
        # padding role R: every value "allowed" so the masked softmax stays finite (loss is masked)
        self._role_values = torch.from_numpy(np.vstack([role_values, np.ones((1, schema.n_values), bool)]))

    def _build(self) -> LinkARNet:
        c = self.config
        return LinkARNet(self.schema.n_values, self.schema.value_role, self.schema.n_roles, c["d_model"],
                         c["n_heads"], c["d_ff"], c["dropout"])

    # ---- training ---------------------------------------------------------------------------------
    def _order_loss(self, values: Tensor, rng: np.random.Generator) -> Tensor:
        """Mean negative log-likelihood per pair of observations ``values`` (B, n) padded with -1,
        under one random order per observation."""
        B, n = values.shape
        valid = values >= 0
        v = values.clamp(min=0)
        roles = torch.where(valid, self.net.value_role[v], self.net.R)
        keys = rng.random((B, n))
        keys[~valid.numpy()] = 2.0                                                   # padding goes last
        rank = torch.from_numpy(np.argsort(np.argsort(keys, axis=1), axis=1))
        before = rank[:, None, :] < rank[:, :, None]                                 # [b, i, j]: j precedes i
        logits = self.net.forward_orders(v, roles, before)                          # (B, n, V)
        # "which further value": a value of the same role that came earlier is not a candidate
        earlier = torch.zeros(B, n, self.schema.n_values, dtype=torch.bool)
        same_role = before & (roles[:, None, :] == roles[:, :, None])              # rare: multi-valued roles
        b_i, i_i, j_i = torch.nonzero(same_role, as_tuple=True)
        earlier[b_i, i_i, v[b_i, j_i]] = True
        cand = self._role_values[roles] & ~earlier
        logp = torch.log_softmax(logits.masked_fill(~cand, float("-inf")), dim=-1)
        nll = -logp.gather(2, v[..., None])[..., 0]
        return (nll * valid).sum() / valid.sum()

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "LinkAR":
        c = self.config
        if valid is None or len(valid) == 0:
            train, valid = split_off_valid(train, seed)
        rng = seed_all(seed)
        self.net = self._build()
        rows = torch.from_numpy(pad_rows(list(train.rows), -1))
        lengths = torch.tensor([len(r) for r in train.rows])
        n_rows = len(train) * int(c["orders_per_epoch"])             # each observation k times, k orders

        def epoch_batches(rng: np.random.Generator) -> Iterator[Callable[[], Tensor]]:
            for idx in minibatches(n_rows, c["batch_size"], rng):
                idx_t = torch.from_numpy(idx % len(train))

                def loss(idx_t: Tensor = idx_t) -> Tensor:
                    width = max(int(lengths[idx_t].max()), 1)
                    return self._order_loss(rows[idx_t, :width], rng)
                yield loss

        ev = missing_one_eval(self.schema, valid)
        res = fit_loop(self.net, epoch_batches, lambda: ev.mrr(self._logits(ev.queries)), rng,
                       epochs=c["epochs"], patience=c["patience"], lr=c["lr"], weight_decay=c["weight_decay"],
                       ema=float(c["ema"]), progress=progress, desc=self.name)
        self.fit_info = {**res.as_dict(), "seed": seed, "train_rows": len(train), "valid_rows": len(valid),
                         "torch_threads": torch.get_num_threads()}
        return self

    # ---- answering --------------------------------------------------------------------------------
    def _forward_queries(self, queries: QueryBatch) -> tuple[Tensor, Tensor]:
        """Logits (n, V) of each query's target as the last factor after its knowns, and candidates."""
        known = known_mask(queries.known, self.schema.n_values)
        target = torch.from_numpy(queries.target)
        logits, _ = self.net(known[:, None], target[:, None])
        return logits[:, 0], self._role_values[target] & ~known

    def _logits(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        out = [np.zeros((0, self.schema.n_values), np.float32)]
        with torch.inference_mode():
            for s in range(0, len(queries), batch):
                out.append(self._forward_queries(queries.slice(s, s + batch))[0].numpy())
        return np.concatenate(out)

    def predict(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        """(n, V): the softmax over each query's candidates (target role values not already known)."""
        out = [np.zeros((0, self.schema.n_values))]
        with torch.inference_mode():
            for s in range(0, len(queries), batch):
                logits, cand = self._forward_queries(queries.slice(s, s + batch))
                z = logits.double().masked_fill(~cand, float("-inf"))
                out.append(torch.softmax(z, dim=1).nan_to_num(0.0).numpy())   # no candidates -> zeros
        return np.concatenate(out)

    def attention(self, queries: QueryBatch) -> np.ndarray:
        """(n, L) attention of the target's query stream over the known pairs, averaged over heads;
        column j belongs to ``queries.known[:, j]`` (padding columns 0); the rest of each row's weight
        is on the start slot."""
        with torch.inference_mode():
            known = known_mask(queries.known, self.schema.n_values)
            _, att = self.net(known[:, None], torch.from_numpy(queries.target)[:, None], return_attention=True)
        a = att[:, 0].double().numpy()
        ids = np.where(queries.known >= 0, queries.known, 0)
        return np.where(queries.known >= 0, np.take_along_axis(a, ids, axis=1), 0.0)

    # ---- persistence ---------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        return module_state(self.net)

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        load_module_state(self.net, tensors)
