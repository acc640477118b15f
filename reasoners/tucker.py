"""TuckER (Balazevic et al. 2019) and the LINK paper's two TuckER baselines, ``tucker`` and ``tucker-plus``.

TuckER scores a triple (subject, relation, object) with a Tucker decomposition of the binary tensor of
a knowledge graph: ``score(s, r, o) = W x1 e_s x2 w_r x3 e_o`` with entity embeddings ``e``, relation
embeddings ``w`` and a shared core tensor ``W``. Training is 1-N scoring: every (subject, relation)
pair is scored against all entities at once, with binary cross-entropy against the multi-hot set of
true objects, label smoothing, batch norm and three dropouts (input, after the core, before the
output). The core is usable on its own for any KG of integer triples: :func:`train_triples`.

The reasoners turn n-ary observations into binary triples between values (entities = value ids):

- ``tucker``: class -> property relations only, one relation per target role. It answers from the
  known class when there is one and otherwise (class unknown, or class is the target) with the prior.
- ``tucker-plus`` (TuckER+): one relation for every ordered pair of roles ``(a, b)``, so every two
  values of one observation give a triple. An n-ary query combines the binary answers of its known
  pairs. ``combine="average"`` is the paper's rule (the mean of the binary probabilities); the default
  ``"product"`` is a product of experts with a learned weight per (known role, target role):

      log p(v | K, t)  =  w0_t log p(v)  +  sum_{k in K}  w_{role(k), t} (log p(v | k, t) - log p(v))  + const

  With all weights 1 that is naive Bayes over the pairwise conditionals; the weights (fitted on the
  validation missing-one queries after the core is trained, with the core frozen) discount correlated
  or useless evidence. An average can only dilute the one informative known among many useless ones.

Both networks are ``torch_base.TorchNetwork`` s: the same seeded fit, the same loop (1-N BCE on the
triples; validation missing-one MRR for early stopping); the registered reasoners wrap them in the
same per-role temperatures (``wrappers.TorchReasoner``).
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, Iterator

import numpy as np
import torch
from torch import Tensor, nn

from linkkb.ontology import Dataset, ModelError, Schema

from .metrics import realistic_rank
from .simple import class_role_id, marginal_counts
from . import cards, configs
from .configs import TuckERCoreConfig
from .torch_base import TorchNetwork
from .wrappers import TorchReasoner
from .torch_util import minibatches
from . import training

#: The TuckER core's settings (``train_triples``' defaults; typed in ``configs.TuckERCoreConfig``).
CORE_DEFAULTS: dict[str, Any] = asdict(TuckERCoreConfig())


class TuckERNet(nn.Module):
    """TuckER: ``bn1(bn0(e_s) x1 (w_r x W)) . E^T`` with dropouts, as the original code; sigmoid = P(tail)."""

    def __init__(self, n_entities: int, n_relations: int, d_e: int, d_r: int, input_dropout: float = 0.0,
                 hidden_dropout1: float = 0.0, hidden_dropout2: float = 0.0) -> None:
        super().__init__()
        self.d_e, self.d_r = d_e, d_r
        self.E = nn.Embedding(n_entities, d_e)
        self.R = nn.Embedding(n_relations, d_r)
        self.W = nn.Parameter(torch.empty(d_r, d_e, d_e).uniform_(-1.0, 1.0))
        self.input_dropout = nn.Dropout(input_dropout)
        self.hidden_dropout1 = nn.Dropout(hidden_dropout1)
        self.hidden_dropout2 = nn.Dropout(hidden_dropout2)
        self.bn0 = nn.BatchNorm1d(d_e)
        self.bn1 = nn.BatchNorm1d(d_e)
        nn.init.xavier_normal_(self.E.weight)
        nn.init.xavier_normal_(self.R.weight)

    def forward(self, h: Tensor, r: Tensor) -> Tensor:
        x = self.input_dropout(self.bn0(self.E(h)))                          # (B, d_e)
        w = (self.R(r) @ self.W.view(self.d_r, -1)).view(-1, self.d_e, self.d_e)
        x = torch.bmm(x.unsqueeze(1), self.hidden_dropout1(w)).squeeze(1)    # (B, d_e)
        x = self.hidden_dropout2(self.bn1(x))
        return x @ self.E.weight.t()                                          # (B, n_entities) logits

    def probabilities(self, h: np.ndarray, r: np.ndarray, batch: int = 4096) -> np.ndarray:
        """Sigmoid scores of (h[i], r[i], every entity), in eval mode, as float32 numpy."""
        was = self.training
        self.eval()
        with torch.no_grad():
            out = [torch.sigmoid(self(torch.as_tensor(h[i:i + batch]), torch.as_tensor(r[i:i + batch]))).numpy()
                   for i in range(0, len(h), batch)]
        self.train(was)
        return np.concatenate(out) if out else np.zeros((0, self.E.num_embeddings), np.float32)


def one_to_n_batches(heads: Tensor, rels: Tensor, targets: Tensor, batch_size: int, label_smoothing: float):
    """Batches and BCE loss of 1-N scoring on (heads[i], rels[i]) -> targets[i] with label smoothing
    ``(1 - ls) * y + 1 / n_entities``, for ``training.train``; returns (batches, loss, steps/epoch)."""
    y_all = (1.0 - label_smoothing) * targets + 1.0 / targets.shape[1]
    n = len(heads)

    def batches(rng: np.random.Generator) -> Iterator[Tensor]:
        for idx in minibatches(n, batch_size, rng):
            if len(idx) < 2 and n >= 2:                  # batch norm needs two rows: borrow one
                idx = np.r_[idx, (idx[0] + 1) % n]
            yield torch.from_numpy(idx)

    def loss(core: nn.Module, idx: Tensor) -> Tensor:
        return nn.functional.binary_cross_entropy_with_logits(core(heads[idx], rels[idx]), y_all[idx])

    return batches, loss, -(-n // batch_size)


def group_triples(triples: np.ndarray, n_entities: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1-N grouping: unique (head, relation) pairs and the multi-hot rows of their tails."""
    triples = np.asarray(triples, dtype=np.int64).reshape(-1, 3)
    keys, inverse = np.unique(triples[:, :2], axis=0, return_inverse=True)
    targets = np.zeros((len(keys), n_entities), dtype=np.float32)
    targets[inverse.reshape(-1), triples[:, 2]] = 1.0
    return keys[:, 0], keys[:, 1], targets


def tail_mrr(model: TuckERNet, triples: np.ndarray, known: np.ndarray | None = None) -> float:
    """Filtered tail-prediction MRR of ``triples`` (realistic rank, ``metrics.realistic_rank``): other
    true tails of the same (head, relation) in ``triples`` or ``known`` do not count against a triple."""
    triples = np.asarray(triples, dtype=np.int64).reshape(-1, 3)
    if not len(triples):
        return float("nan")
    pool = triples if known is None else np.concatenate([triples, np.asarray(known).reshape(-1, 3)])
    true_tails: dict[tuple[int, int], set[int]] = {}
    for h, r, t in pool.tolist():
        true_tails.setdefault((h, r), set()).add(t)
    probs = model.probabilities(triples[:, 0], triples[:, 1])
    cand = np.ones(probs.shape, dtype=bool)
    for i, (h, r, t) in enumerate(triples.tolist()):
        cand[i, [o for o in true_tails[(h, r)] if o != t]] = False
    return float(np.mean(1.0 / realistic_rank(probs, triples[:, 2], cand)))


def train_triples(triples: np.ndarray, n_entities: int, n_relations: int, *, valid: np.ndarray | None = None,
                  seed: int = 0, progress: bool = False, max_epochs: int = 500, eval_every: int = 10,
                  patience: int = 5, threads: int = 1, **hparams: Any) -> TuckERNet:
    """Train TuckER on integer (head, relation, tail) triples (any KG) and return the module.

    ``hparams`` override :data:`CORE_DEFAULTS`. With ``valid`` triples, validation (filtered tail
    MRR) every ``eval_every`` epochs selects the weights kept and stops after ``patience``
    validations without improvement. The same loop and seeding as the reasoners
    (``training.train``); the module has ``probabilities(h, r)`` and ``fit_info``.

    Example: a KG where relation ``r`` maps ``h`` to ``(h + r) % n``::

        triples = np.array([(h, r, (h + r) % 10) for h in range(10) for r in range(3)])
        model = train_triples(triples, n_entities=10, n_relations=3, max_epochs=300)
        model.probabilities(np.array([4]), np.array([2])).argmax()   # -> 6
    """
    unknown = set(hparams) - set(CORE_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown TuckER hyperparameters {sorted(unknown)}; valid: {sorted(CORE_DEFAULTS)}")
    hp = {**CORE_DEFAULTS, **hparams}
    heads, rels, targets = group_triples(triples, n_entities)
    train_set = np.asarray(triples).reshape(-1, 3)
    with training.seeded(seed, threads) as rng:
        model = TuckERNet(n_entities, n_relations, hp["d_e"], hp["d_r"], hp["input_dropout"],
                          hp["hidden_dropout1"], hp["hidden_dropout2"])
        batches, loss, spe = one_to_n_batches(torch.from_numpy(heads), torch.from_numpy(rels),
                                              torch.from_numpy(targets), hp["batch_size"], hp["label_smoothing"])
        has_valid = valid is not None and len(valid) > 0
        sched = training.Schedule(max_steps=max_epochs * spe, eval_steps=eval_every * spe,
                                  patience=patience if has_valid else 10 ** 9)
        run = training.new_run(model, lr=hp["lr"], weight_decay=0.0, ema=0.0)
        res = training.train(run, batches, loss, (lambda m: tail_mrr(m, valid, train_set)) if has_valid else
                             (lambda m: 0.0), rng, sched, progress=progress, desc="tucker")
    model.fit_info = {**res.as_dict(), "best_valid_mrr": res.best_score if has_valid else None}
    return model


# ---- the reasoners --------------------------------------------------------------------------------

class TuckERReasonerNet(nn.Module):
    """The TuckER core plus what a reasoner answers with: the training counts (prior fallback) and,
    for TuckER+, the combination weights ``w`` (R + 1, R): row R weighs the prior."""

    def __init__(self, n_values: int, n_relations: int, n_roles: int, cfg: dict[str, Any], weights: bool) -> None:
        super().__init__()
        self.core = TuckERNet(n_values, n_relations, cfg["d_e"], cfg["d_r"], cfg["input_dropout"],
                              cfg["hidden_dropout1"], cfg["hidden_dropout2"])
        self.register_buffer("counts", torch.zeros(n_values, dtype=torch.float64))
        # start as a geometric mean of the experts (weights 1/R), which early stopping of the core
        # validates; with weights 1 (naive Bayes) ~20 correlated knowns are wildly overconfident
        self.w = nn.Parameter(torch.cat([torch.full((n_roles, n_roles), 1.0 / n_roles),
                                         torch.ones(1, n_roles)])) if weights else None

    def forward(self, h: Tensor, r: Tensor) -> Tensor:
        return self.core(h, r)


class _TuckERNetwork(TorchNetwork):
    """Shared by ``tucker`` and ``tucker-plus``: subclasses say which (head, relation) groups exist and
    how a query's logits are read from the table of binary probabilities of those groups."""

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        if self.config["targets"] not in ("set", "frequency"):
            raise ModelError(f"{self.name}: targets must be 'set' or 'frequency', not {self.config['targets']!r}")
        self._table_cache: tuple[int, Tensor] | None = None

    # subclass interface ---------------------------------------------------------------------------
    def n_relations(self) -> int:
        raise NotImplementedError

    def group_counts(self, train: Dataset) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(heads, relations, tail count rows, head counts) of every (head, relation) seen in train."""
        raise NotImplementedError

    def table_keys(self) -> tuple[np.ndarray, np.ndarray]:
        """(heads, relations) whose probabilities ``query_logits`` reads, in the order it indexes them."""
        raise NotImplementedError

    # shared ---------------------------------------------------------------------------------------
    def build(self, cfg: dict[str, Any]) -> TuckERReasonerNet:
        net = TuckERReasonerNet(self.schema.n_values, self.n_relations(), self.schema.n_roles, cfg,
                                weights=cfg.get("combine") == "product")
        if getattr(self, "_counts", None) is not None:
            net.counts.copy_(self._counts)
        return net

    def prepare(self, train: Dataset) -> None:
        self._table_cache = None
        self._counts = torch.from_numpy(marginal_counts(train))
        heads, rels, tail_counts, head_counts = self.group_counts(train)
        if len(heads) == 0:
            raise ModelError(f"{self.name}: the training data gives no triples to learn from")
        if self.config["targets"] == "set":
            targets = (tail_counts > 0).astype(np.float32)
        else:
            targets = (tail_counts / np.maximum(head_counts[:, None], 1.0)).astype(np.float32)
        self._groups = (torch.from_numpy(heads), torch.from_numpy(rels), torch.from_numpy(targets))

    def batches(self, cfg: dict[str, Any]):
        batches, loss, spe = one_to_n_batches(*self._groups, int(cfg["batch_size"]), float(cfg["label_smoothing"]))
        return batches, (lambda net, idx: loss(net.core, idx)), spe

    def table(self, net: TuckERReasonerNet) -> Tensor:
        """log P(tail | head, relation) of every group ``query_logits`` reads. Cached while the core's
        weights are unchanged (their in-place version counters), so answering computes it once."""
        key = (id(net), tuple(p._version for p in net.core.parameters()))
        if self._table_cache is not None and self._table_cache[0] == key:
            return self._table_cache[1]
        h, r = self.table_keys()
        was = net.training
        net.eval()
        with torch.no_grad():
            t = torch.cat([nn.functional.logsigmoid(net(torch.from_numpy(h[i:i + 4096]), torch.from_numpy(r[i:i + 4096])))
                           for i in range(0, len(h), 4096)]).double()
        net.train(was)
        self._table_cache = (key, t)
        return t

    def log_prior(self, net: TuckERReasonerNet) -> Tensor:
        return torch.log(net.counts + self.config["alpha"])

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False,
            reseed: tuple[int, list[int], str] | None = None):
        super().fit(train, valid, seed, progress, reseed)
        self.fit_info["n_groups"] = int(len(self._groups[0]))
        return self

    def load_state(self, tensors: dict[str, np.ndarray], prefix: str = "net.") -> None:
        self._table_cache = None
        super().load_state(tensors, prefix)


class TuckERNetwork(_TuckERNetwork):
    """TuckER on class -> property triples: (class value, target role, value) for every non-class
    value of every training observation, one relation per role. It can only use the class: with a
    known class it ranks the target role's values by TuckER's probabilities; without one (or when
    class is the target) it answers with the prior, like Co-Occur."""

    Config = configs.TuckERConfig

    def _class(self) -> tuple[int, slice]:
        r = class_role_id(self.schema, self.config["class_role"])
        return r, self.schema.role_slice(r)

    def n_relations(self) -> int:
        return self.schema.n_roles

    def group_counts(self, train: Dataset):
        cr, cs = self._class()
        n_cls, V, R = cs.stop - cs.start, self.schema.n_values, self.schema.n_roles
        tails = np.zeros((n_cls, R, V))
        heads = np.zeros(n_cls)
        role = self.schema.value_role
        for row in train.rows:
            others = row[role[row] != cr]
            for c in row[role[row] == cr] - cs.start:
                tails[c, role[others], others] += 1.0
                heads[c] += 1.0
        seen = tails.sum(2) > 0
        c_idx, r_idx = np.nonzero(seen)
        return c_idx + cs.start, r_idx, tails[c_idx, r_idx], heads[c_idx]

    def table_keys(self) -> tuple[np.ndarray, np.ndarray]:
        _, cs = self._class()
        n_cls, R = cs.stop - cs.start, self.schema.n_roles
        return np.repeat(np.arange(cs.start, cs.stop), R), np.tile(np.arange(R), n_cls)

    def query_logits(self, net: TuckERReasonerNet, known: Tensor, target: Tensor) -> Tensor:
        """log of the mean binary probability over the known classes; log prior without a class."""
        cr, cs = self._class()
        R, V = self.schema.n_roles, self.schema.n_values
        table = self.table(net).exp().view(cs.stop - cs.start, R, V)          # P(v | class c, role t)
        onehot = known[:, cs].double()                                         # (B, n_cls)
        n_cls = onehot.sum(1)
        by_class = torch.einsum("bc,cbv->bv", onehot, table[:, target]) / n_cls.clamp(min=1)[:, None]
        use = (n_cls > 0) & (target != cr)
        return torch.where(use[:, None], by_class.clamp(min=1e-30).log(), self.log_prior(net)[None])


class TuckERPlusNetwork(_TuckERNetwork):
    """TuckER+ (LINK paper): TuckER on binary relations between all ordered pairs of roles, relation
    id ``role_a * n_roles + role_b``; every two values ``u != v`` of a training observation give the
    triple (u, (role(u), role(v)), v). An n-ary query combines the binary answers of its knowns:
    ``combine`` "product" (default: weighted product of experts, weights fitted on validation) or
    "average" (the paper's mean of probabilities); with no knowns, the prior."""

    Config = configs.TuckERPlusConfig

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        if self.config["combine"] not in ("product", "average"):
            raise ModelError(f"tucker-plus: combine must be 'product' or 'average', not {self.config['combine']!r}")

    def n_relations(self) -> int:
        return self.schema.n_roles ** 2

    def group_counts(self, train: Dataset):
        V, R = self.schema.n_values, self.schema.n_roles
        role = self.schema.value_role
        pair = np.zeros((V, V))
        for row in train.rows:
            pair[np.ix_(row, row)] += 1.0
        own = np.diag(pair).copy()                             # observations holding each value
        np.fill_diagonal(pair, 0.0)
        heads, rels, tails, head_counts = [], [], [], []
        for u in range(V):
            for b in range(R):
                row = np.where(role == b, pair[u], 0.0)
                if row.sum() > 0:
                    heads.append(u)
                    rels.append(role[u] * R + b)
                    tails.append(row)
                    head_counts.append(own[u])
        return (np.asarray(heads, np.int64), np.asarray(rels, np.int64),
                np.asarray(tails).reshape(-1, V), np.asarray(head_counts))

    def table_keys(self) -> tuple[np.ndarray, np.ndarray]:
        V, R = self.schema.n_values, self.schema.n_roles
        u = np.repeat(np.arange(V), R)
        t = np.tile(np.arange(R), V)
        return u, self.schema.value_role[u] * R + t

    def query_logits(self, net: TuckERReasonerNet, known: Tensor, target: Tensor) -> Tensor:
        """One target role at a time: only its values are candidates, so the pairwise table needed
        is (V knowns, V_t candidates) and never (batch, V, V)."""
        R, V = self.schema.n_roles, self.schema.n_values
        table = self.table(net).view(V, R, V)                                  # log P(v | u, role t)
        lp_all = self.log_prior(net)
        k_all = known.double()                                                 # (B, V) multi-hot of the knowns
        out = torch.zeros(len(target), V, dtype=torch.float64)
        value_role = torch.from_numpy(self.schema.value_role)
        for t in torch.unique(target).tolist():
            rows, cols = torch.nonzero(target == t)[:, 0], self.schema.role_slice(t)
            k, T = k_all[rows], table[:, t, cols]                              # (B_t, V), (V, V_t)
            lp = torch.log_softmax(lp_all[cols], 0)                            # log p(v) over role t
            n_known = k.sum(1, keepdim=True)
            if self.config["combine"] == "average":                           # the paper: mean probability
                avg = (k @ T.exp()) / n_known.clamp(min=1)
                z = torch.where(n_known > 0, avg.clamp(min=1e-30).log(), lp)
            else:  # weighted product of experts: w0_t log p(v) + sum_k w_{role k, t} (log p(v | k) - log p(v))
                w = net.w.double()
                z = w[R, t] * lp + (k * w[value_role, t]) @ (T - lp)
            out[rows.unsqueeze(1), torch.arange(cols.start, cols.stop)] = z
        return out

    def after_fit(self, train: Dataset, valid: Dataset, ev: Any, rng: np.random.Generator) -> None:
        """Fit the combination weights on the validation missing-one queries, the core frozen."""
        if self.config["combine"] != "product":
            return
        from .torch_util import known_mask

        net = self.net
        known, target = known_mask(ev.queries.known, self.schema.n_values), torch.from_numpy(ev.queries.target)
        true = torch.from_numpy(ev.true)
        cand = self._role_values[target] & ~known
        opt = torch.optim.Adam([net.w], lr=0.05)                               # the core stays frozen
        for _ in range(int(self.config["combine_steps"])):
            z = self.query_logits(net, known, target).masked_fill(~cand, float("-inf"))
            nll = -torch.log_softmax(z, 1).gather(1, true[:, None]).mean()
            loss = nll + self.config["combine_l2"] * (net.w[:-1] ** 2).sum()
            opt.zero_grad()
            loss.backward()
            opt.step()


class TuckER(TorchReasoner):
    """TuckER on class -> property triples (the network above), calibrated."""

    card = cards.TUCKER               # name, description, numpy answerer, settings (configs.TuckERConfig)
    network = TuckERNetwork


class TuckERPlus(TorchReasoner):
    """TuckER+ on all role-pair relations (the network above), calibrated."""

    card = cards.TUCKER_PLUS          # name, description, numpy answerer, settings (configs.TuckERPlusConfig)
    network = TuckERPlusNetwork
