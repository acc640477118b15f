"""Answers from a stored torch reasoner without importing torch: the forward passes in numpy.

``import torch`` alone takes ~2 s on a small machine, far more than answering one query. A model
folder that is loaded only to answer (``load_model(path, answer_only=True)``, what the KB does for
``ask``, ``infer`` and the service) is read with ``safetensors.numpy`` and run here. The weights
keep the names the torch modules gave them (``net.block.q.weight`` ...), and each function below is
the eval-mode forward pass of one ``nn.Module`` written out:

    link-ae      LinkAENet    (link_ae.py)    Block over the vocabulary, query pair as the extra key
    link-ar      LinkARNet    (link_ar.py)    the same Block, learned start slot as the extra key
    logreg       LogRegNet    (logreg.py)     b + x A
    tucker       TuckER       (tucker.py)     mean P(v | class) over the known classes, prior without
    tucker-plus  TuckER+      (tucker.py)     weighted product (or average) of pairwise experts

and ``AnswerOnly.predict`` applies what ``TorchReasoner.predict`` applies: the per-role temperature,
the candidate mask (the target role's values not already known), a softmax in float64, and the
experts' mix where the model has experts (``experts.mix``: lca is numpy, logreg answers here too).
The numbers agree with torch's to float32 rounding and the rankings are the same (``tests/test_numpy_forward.py``
checks every reasoner here against its torch twin).

An answer-only model can answer, explain (``attention`` for LINK-AE/AR), hash and save itself; it
cannot train. ``torch_model()`` loads the torch reasoner from the same weights, and the environment
variable ``LINKKB_TORCH_ANSWERS=1`` makes ``load_model`` return the torch reasoner everywhere.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from linkkb.ontology import ModelError, QueryBatch, Schema

from . import cards
from .base import Reasoner
from .experts import load_experts, mix
from .metrics import candidate_mask
from .numpy_ops import (Weights, batch_norm, blas_threads, block, candidate_softmax, known_columns, known_mask,
                        linear, log_sigmoid)
from .simple import class_role_id

# ---- the networks ------------------------------------------------------------------------------
def link_forward(W: Weights, cfg: dict[str, Any], schema: Schema, known: np.ndarray, target: np.ndarray,
                 start_slot: bool, cache: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """LinkAENet (``start_slot=False``) and LinkARNet (``True``): logits (B, V) and attention (B, V+1).

        tokens = E_value[:V] + E_role[role(.)]         the content of every possible known pair
        x_q    = E_value[V] + E_role[target]           [MASK] (AE) / x_query (AR) + the target role
        h      = Block(x_q; tokens visible where known; extra key = x_q (AE) or the start slot (AR))
        logits = FCN(h) E_value[:V]^T  (+ b + known A with ``linear``)

    ``cache`` (a dict the caller keeps for these weights) holds what depends on the weights alone:
    the tokens and their key/value projections (and the start slot's), the same numbers every call.
    """
    V = schema.n_values
    E_v, E_r = W["value_emb.weight"], W["role_emb.weight"]
    x_q = E_v[V] + E_r[target]
    kv = cache.get("tokens") if cache is not None else None
    if kv is None:
        tokens = E_v[:V] + E_r[schema.value_role]
        kv = (tokens, linear(W, "block.kv", tokens), linear(W, "block.kv", W["start"][None]) if start_slot else None)
        if cache is not None:
            cache["tokens"] = kv
    tokens, kv_t, kv_s = kv
    extra = W["start"][None] if start_slot else x_q
    kv_e = kv_s if start_slot else linear(W, "block.kv", x_q)
    h, att = block(W, "block", int(cfg["n_heads"]), x_q, tokens, known, extra, kv=(kv_t, kv_e))
    logits = linear(W, "fcn", h) @ E_v[:V].T
    if "A" in W:
        logits = logits + W["b"] + known.astype(np.float32) @ W["A"]
    return logits, att


def tucker_log_table(W: Weights, heads: np.ndarray, rels: np.ndarray) -> np.ndarray:
    """TuckERNet: log sigmoid(bn1(bn0(e_h) x1 (w_r x W)) E^T), float64 (B, n_entities)."""
    E, d_r = W["core.E.weight"], W["core.R.weight"].shape[1]
    d_e = E.shape[1]
    x = batch_norm(W, "core.bn0", E[heads])                                              # (B, d_e)
    w = (W["core.R.weight"][rels] @ W["core.W"].reshape(d_r, -1)).reshape(-1, d_e, d_e)    # (B, d_e, d_e)
    x = batch_norm(W, "core.bn1", np.einsum("bi,bij->bj", x, w))
    return log_sigmoid(x @ E.T).astype(np.float64)


def tucker_logits(W: Weights, cfg: dict[str, Any], schema: Schema, known: np.ndarray, target: np.ndarray,
                  table: np.ndarray) -> np.ndarray:
    """TuckER: log of the mean P(v | class c, role t) over the known classes; log prior without one."""
    cr = class_role_id(schema, cfg["class_role"])
    cs, R, V = schema.role_slice(cr), schema.n_roles, schema.n_values
    p = np.exp(table).reshape(cs.stop - cs.start, R, V)                      # P(v | class c, role t)
    onehot = known[:, cs].astype(np.float64)
    n_cls = onehot.sum(1)
    by_class = np.einsum("bc,cbv->bv", onehot, p[:, target]) / np.maximum(n_cls, 1)[:, None]
    use = (n_cls > 0) & (target != cr)
    log_prior = np.log(W["counts"] + cfg["alpha"])
    return np.where(use[:, None], np.log(np.maximum(by_class, 1e-30)), log_prior[None])


def tucker_plus_logits(W: Weights, cfg: dict[str, Any], schema: Schema, known: np.ndarray, target: np.ndarray,
                       table: np.ndarray) -> np.ndarray:
    """TuckER+, one target role t at a time over its values (log P(v | u, t) = table[u, t, v]):

        product:  w[R, t] log p(v) + sum_{k in K} w[role(k), t] (log P(v | k, t) - log p(v))
        average:  log mean_{k in K} P(v | k, t)          (log p(v) without knowns)
    """
    R, V = schema.n_roles, schema.n_values
    table = table.reshape(V, R, V)
    log_prior = np.log(W["counts"] + cfg["alpha"])
    k_all = known.astype(np.float64)
    out = np.zeros((len(target), V))
    for t in np.unique(target).tolist():
        rows, cols = np.flatnonzero(target == t), schema.role_slice(t)
        k, T = k_all[rows], table[:, t, cols]                               # (B_t, V), (V, V_t)
        lp = log_prior[cols] - np.logaddexp.reduce(log_prior[cols])         # log p(v) over role t
        n_known = k.sum(1, keepdims=True)
        if cfg["combine"] == "average":
            avg = (k @ np.exp(T)) / np.maximum(n_known, 1)
            z = np.where(n_known > 0, np.log(np.maximum(avg, 1e-30)), lp)
        else:
            w = W["w"].astype(np.float64)
            z = w[R, t] * lp + (k * w[schema.value_role, t]) @ (T - lp)
        out[rows[:, None], np.arange(cols.start, cols.stop)] = z
    return out


# ---- the answer-only reasoners ---------------------------------------------------------------------
class AnswerOnly(Reasoner):
    """A stored torch reasoner that answers in numpy: ``predict`` is ``TorchReasoner.predict`` with
    the network's forward pass replaced by the numpy one. ``name``, ``version`` and ``exact_joint``
    are the torch reasoner's (a test keeps them equal)."""

    torch_class: ClassVar[str] = ""          # "module:Class" of the torch twin: its card's target

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "card" in cls.__dict__:
            cls.torch_class = cls.card.target

    def __init__(self, schema: Schema, config: dict[str, Any], tensors: Weights) -> None:
        self.checked_config(config)          # the stored keys and types, as the torch reasoner checks them
        self.schema, self.config, self.fit_info = schema, dict(config), {}
        self.tensors = dict(tensors)          # as read from weights.safetensors: state() gives them back
        self.W = {k[4:]: v for k, v in tensors.items() if k.startswith("net.")}
        # an ensemble's other networks (``member<i>.``), answered one after the other through self.W
        self.member_W = [self.W] + [{k[len(f"member{i}."):]: v for k, v in tensors.items() if k.startswith(f"member{i}.")}
                                    for i in range(1, int(config.get("ensemble", 1)))]
        t = np.asarray(tensors["temperature"], dtype=np.float64)
        if t.shape != (schema.n_roles,):
            raise ValueError(f"temperature has shape {t.shape}, the schema needs ({schema.n_roles},)")
        self.temperature = t
        self.experts = load_experts(schema, tensors, answer_only=True)
        self.derived: dict[int, dict] = {}    # per network (id of its weights): what depends on them alone
        self.fitted = True
        self.check()

    def check(self) -> None:
        """Raise KeyError / ValueError when the weights do not fit (one query with no knowns per role)."""
        R = self.schema.n_roles
        self.predict(QueryBatch.from_lists([[] for _ in range(R)], list(range(R))))

    def logits(self, known: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(B, V) logits before the temperature, for the (B, V) bool known sets and (B,) target roles."""
        raise NotImplementedError

    def predict(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        """(n, V): softmax(logits / T[target role]) over each query's candidates; zero rows when none."""
        out = [np.zeros((0, self.schema.n_values))]
        with blas_threads(int(self.config.get("threads", 1))):
            for s in range(0, len(queries), batch):
                q = queries.slice(s, s + batch)
                known = known_mask(q.known, self.schema.n_values)
                cand = candidate_mask(self.schema, q)
                z = self.answer_logits(known, q.target, cand) / self.temperature[q.target, None]
                out.append(candidate_softmax(z, cand))
        return mix(np.concatenate(out), queries, self.experts)

    def answer_logits(self, known: np.ndarray, target: np.ndarray, cand: np.ndarray) -> np.ndarray:
        """float64 logits; for an ensemble the mean of its networks' log-probabilities over ``cand``
        (as ``TorchReasoner.answer_logits``)."""
        if len(self.member_W) == 1:
            return self.logits(known, target).astype(np.float64)
        first, out = self.W, []
        try:
            for W in self.member_W:
                self.W = W
                z = np.where(cand, self.logits(known, target).astype(np.float64), -np.inf)
                top = np.where(cand.any(1), z.max(1, initial=-np.inf), 0.0)[:, None]
                out.append(z - top - np.log(np.where(cand, np.exp(z - top), 0.0).sum(1, keepdims=True).clip(1e-300)))
        finally:
            self.W = first
        return np.mean(out, axis=0)

    def fit(self, *args: Any, **kwargs: Any) -> "AnswerOnly":
        raise ModelError(f"{self.name}: this model was loaded to answer only (numpy, no torch); "
                         "train a new one, or load it with load_model(path) to get the torch reasoner")

    def state(self) -> Weights:
        return dict(self.tensors)

    def torch_model(self) -> Reasoner:
        """The torch reasoner with these weights (imports torch)."""
        import importlib

        module, _, attr = self.torch_class.partition(":")
        model = getattr(importlib.import_module(module), attr)(self.schema, **self.config)
        model.load_state(self.tensors)
        model.fit_info = self.fit_info
        return model


class LinkAEAnswers(AnswerOnly):
    card, version, exact_joint = cards.LINK_AE, "0.1.0", False
    start_slot = False                  # the extra key: the query pair itself (AE) or a start slot (AR)

    def logits(self, known: np.ndarray, target: np.ndarray) -> np.ndarray:
        z, _ = link_forward(self.W, self.config, self.schema, known, target, self.start_slot,
                            self.derived.setdefault(id(self.W), {}))
        # LINK-AE with the bce loss: softmax(log sigmoid(z)) == the sigmoid scores renormalised
        return log_sigmoid(z) if self.config.get("loss") == "bce" else z

    def attention(self, queries: QueryBatch) -> np.ndarray:
        """As ``LinkAE.attention`` / ``LinkAR.attention``: (n, L) attention of the query over the known
        pairs, averaged over heads (padding columns 0; the rest of a row is on the extra key)."""
        known = known_mask(queries.known, self.schema.n_values)
        with blas_threads(int(self.config.get("threads", 1))):
            _, att = link_forward(self.W, self.config, self.schema, known, queries.target, self.start_slot,
                                  self.derived.setdefault(id(self.W), {}))
        return known_columns(att.astype(np.float64), queries)


class LinkARAnswers(LinkAEAnswers):
    card, version, exact_joint = cards.LINK_AR, "0.1.0", True
    start_slot = True


class LinkAEPaperAnswers(LinkAEAnswers):
    card = cards.LINK_AE_PAPER


class LinkARPaperAnswers(LinkARAnswers):
    card = cards.LINK_AR_PAPER


class LogRegAnswers(AnswerOnly):
    card, version, exact_joint = cards.LOGREG, "0.1.0", False

    def logits(self, known: np.ndarray, target: np.ndarray) -> np.ndarray:
        return self.W["b"] + known.astype(np.float32) @ self.W["A"]


class TuckERAnswers(AnswerOnly):
    card, version, exact_joint = cards.TUCKER, "0.1.0", False
    combine = staticmethod(tucker_logits)       # table of binary answers -> a query's logits
    _table: np.ndarray | None = None            # log P(tail | head, relation): computed once

    def table_keys(self) -> tuple[np.ndarray, np.ndarray]:
        """(class value, role) of every class and role, as ``TuckER.table_keys``."""
        cs, R = self.schema.role_slice(class_role_id(self.schema, self.config["class_role"])), self.schema.n_roles
        return np.repeat(np.arange(cs.start, cs.stop), R), np.tile(np.arange(R), cs.stop - cs.start)

    def logits(self, known: np.ndarray, target: np.ndarray) -> np.ndarray:
        if self._table is None:
            self._table = tucker_log_table(self.W, *self.table_keys())
        return self.combine(self.W, self.config, self.schema, known, target, self._table)


class TuckERPlusAnswers(TuckERAnswers):
    card, version, exact_joint = cards.TUCKER_PLUS, "0.1.0", False
    combine = staticmethod(tucker_plus_logits)

    def table_keys(self) -> tuple[np.ndarray, np.ndarray]:
        """(u, relation (role(u), t)) for every value u and role t, as ``TuckERPlus.table_keys``."""
        V, R = self.schema.n_values, self.schema.n_roles
        u = np.repeat(np.arange(V), R)
        return u, self.schema.value_role[u] * R + np.tile(np.arange(R), V)
