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
  values of one observation give a triple. A candidate's score for an n-ary query is the average of its
  binary probabilities with each known pair; with no knowns it answers with the prior.

Training selects the epoch with the best validation missing-one MRR (early stopping with patience)
when a valid split is given, and is deterministic given the seed (torch's global RNG is forked, so
callers' random state is left alone).
"""

from __future__ import annotations

import copy
import time
from contextlib import contextmanager
from typing import Any, Callable

import numpy as np

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema

from .base import Reasoner, normalise_rows
from .metrics import missing_one, quick_mrr
from .simple import class_role_id, marginal_counts

#: Defaults of the TuckER core (see ``train_triples``), chosen by validation MRR on the built-in
#: household world as first shipped (commit 6186508; Dataset.split(0): 1024 training observations;
#: test MRR in brackets). The original paper's d_e = d_r = 200, lr 5e-4, dropouts 0.3/0.4/0.5 suit
#: FB15k-sized graphs with many batches per epoch; a LINK-sized graph has ~200 (tucker) or ~3000
#: (tucker-plus) 1-N rows, i.e. 2-25 batches an epoch, and lr 5e-4 undertrains: at d 64/32 tucker
#: reached validation MRR 0.44 [test 0.42, below the prior's 0.58]. d 32/16, lr 0.03, no dropout
#: gave tucker 0.718 [0.736] in 8 s and tucker-plus 0.678 [0.727] in 19 s, as good as d 64/32 with
#: dropout 0.1 (0.722 / 0.676) at a third of the time; d 200 was not run (its core costs ~60x that of
#: d 64/32 per row). Patience 15 instead of 5 gained ~0.01 validation MRR for twice the time.
#: ``threads`` is the number of torch CPU threads used while training and predicting (restored
#: afterwards): these models are small, and on a busy CPU one thread was 15x faster than two.
CORE_DEFAULTS: dict[str, Any] = {
    "d_e": 32, "d_r": 16, "input_dropout": 0.0, "hidden_dropout1": 0.0, "hidden_dropout2": 0.0,
    "label_smoothing": 0.1, "lr": 0.03, "lr_decay": 1.0, "batch_size": 128,
    "max_epochs": 500, "eval_every": 10, "patience": 5, "threads": 1,
}


@contextmanager
def torch_threads(n: int):
    """Run torch with ``n`` CPU threads (0: leave as is), restoring the previous count after."""
    torch = _torch()
    before = torch.get_num_threads()
    if n > 0:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _torch():
    import torch  # heavy: imported where used (see ARCHITECTURE.md)

    return torch


def build_model(n_entities: int, n_relations: int, d_e: int, d_r: int, input_dropout: float,
                hidden_dropout1: float, hidden_dropout2: float):
    """A TuckER module (torch ``nn.Module``); ``forward(h, r)`` gives (batch, n_entities) logits."""
    torch = _torch()
    nn = torch.nn

    class TuckERModel(nn.Module):
        """TuckER: ``sigmoid(bn1(bn0(e_s) x1 (w_r x W)) . E^T)`` with dropouts, as the original code."""

        def __init__(self) -> None:
            super().__init__()
            self.n_entities, self.n_relations, self.d_e, self.d_r = n_entities, n_relations, d_e, d_r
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

        def forward(self, h, r):
            x = self.input_dropout(self.bn0(self.E(h)))                          # (B, d_e)
            w = (self.R(r) @ self.W.view(self.d_r, -1)).view(-1, self.d_e, self.d_e)
            x = torch.bmm(x.unsqueeze(1), self.hidden_dropout1(w)).squeeze(1)    # (B, d_e)
            x = self.hidden_dropout2(self.bn1(x))
            return x @ self.E.weight.t()                                          # (B, n_entities)

        def probabilities(self, h: np.ndarray, r: np.ndarray, batch: int = 1024) -> np.ndarray:
            """Sigmoid scores of (h[i], r[i], every entity), in eval mode, as float32 numpy."""
            was = self.training
            self.eval()
            out = []
            with torch.no_grad():
                for i in range(0, len(h), batch):
                    hh = torch.as_tensor(h[i:i + batch], dtype=torch.long)
                    rr = torch.as_tensor(r[i:i + batch], dtype=torch.long)
                    out.append(torch.sigmoid(self(hh, rr)).numpy())
            self.train(was)
            return np.concatenate(out) if out else np.zeros((0, n_entities), np.float32)

    return TuckERModel()


def fit_one_to_n(model, heads: np.ndarray, rels: np.ndarray, targets: np.ndarray, *, lr: float = 5e-4,
                 lr_decay: float = 1.0, batch_size: int = 128, label_smoothing: float = 0.1,
                 max_epochs: int = 200, eval_every: int = 5, patience: int = 4,
                 evaluate: Callable[[Any], float] | None = None, seed: int = 0, progress: bool = False,
                 desc: str = "tucker") -> dict[str, Any]:
    """Train ``model`` with 1-N scoring on (heads[i], rels[i]) -> ``targets[i]`` (a (n, n_entities)
    multi-hot or soft target row), Adam and BCE with label smoothing ``(1 - ls) * y + 1 / n_entities``.

    ``evaluate(model) -> score`` (higher is better, e.g. validation MRR) is called every
    ``eval_every`` epochs; training stops after ``patience`` evaluations without improvement and the
    best weights are restored. Without ``evaluate`` it trains ``max_epochs`` epochs. Returns training
    info (epochs run, best epoch and score, final loss, history). Call inside a seeded RNG context.
    """
    torch = _torch()
    from tqdm.auto import tqdm

    rng = np.random.default_rng(seed)
    h_all = torch.as_tensor(heads, dtype=torch.long)
    r_all = torch.as_tensor(rels, dtype=torch.long)
    y_all = torch.as_tensor(targets, dtype=torch.float32)
    y_all = (1.0 - label_smoothing) * y_all + 1.0 / y_all.shape[1]
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, lr_decay)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    best = {"score": -np.inf, "epoch": 0, "state": None}
    history: list[dict[str, float]] = []
    bad, loss_value, epoch = 0, float("nan"), 0
    bar = tqdm(range(1, max_epochs + 1), desc=desc, disable=not progress, leave=False, unit="epoch")
    for epoch in bar:
        model.train()
        order = torch.as_tensor(rng.permutation(len(heads)), dtype=torch.long)
        total = 0.0
        for i in range(0, len(order), batch_size):
            idx = order[i:i + batch_size]
            if len(idx) < 2 and len(order) >= 2:   # batch norm needs two rows: fold a lone row back
                idx = order[i - 1:i + batch_size]
            opt.zero_grad()
            loss = loss_fn(model(h_all[idx], r_all[idx]), y_all[idx])
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        sched.step()
        loss_value = total / max(len(order), 1)
        record = {"epoch": epoch, "loss": loss_value}
        if evaluate is not None and (epoch % eval_every == 0 or epoch == max_epochs):
            score = float(evaluate(model))
            record["valid_mrr"] = score
            if score > best["score"]:
                best = {"score": score, "epoch": epoch, "state": copy.deepcopy(model.state_dict())}
                bad = 0
            else:
                bad += 1
            bar.set_postfix(loss=f"{loss_value:.4f}", val_mrr=f"{score:.3f}", best=f"{best['score']:.3f}")
        else:
            bar.set_postfix(loss=f"{loss_value:.4f}")
        history.append(record)
        if evaluate is not None and bad >= patience:
            break
    bar.close()
    if best["state"] is not None:
        model.load_state_dict(best["state"])
    model.eval()
    return {"epochs": epoch, "best_epoch": best["epoch"] or epoch,
            "best_valid_mrr": None if best["state"] is None else best["score"],
            "final_loss": loss_value, "history": history}


def group_triples(triples: np.ndarray, n_entities: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1-N grouping: unique (head, relation) pairs and the multi-hot rows of their tails."""
    triples = np.asarray(triples, dtype=np.int64).reshape(-1, 3)
    keys, inverse = np.unique(triples[:, :2], axis=0, return_inverse=True)
    targets = np.zeros((len(keys), n_entities), dtype=np.float32)
    targets[inverse.reshape(-1), triples[:, 2]] = 1.0
    return keys[:, 0], keys[:, 1], targets


def tail_mrr(model, triples: np.ndarray, known: np.ndarray | None = None) -> float:
    """Filtered tail-prediction MRR of ``triples``: other true tails of the same (head, relation) in
    ``triples`` or ``known`` do not count against a triple (Bordes et al.'s filtered setting)."""
    triples = np.asarray(triples, dtype=np.int64).reshape(-1, 3)
    pool = triples if known is None else np.concatenate([triples, np.asarray(known).reshape(-1, 3)])
    true_tails: dict[tuple[int, int], set[int]] = {}
    for h, r, t in pool.tolist():
        true_tails.setdefault((h, r), set()).add(t)
    probs = model.probabilities(triples[:, 0], triples[:, 1])
    rr = []
    for (h, r, t), p in zip(triples.tolist(), probs):
        p = p.copy()
        others = [o for o in true_tails[(h, r)] if o != t]
        p[others] = -np.inf
        rr.append(1.0 / (1.0 + (p > p[t]).sum() + ((p == p[t]).sum() - 1) / 2.0))
    return float(np.mean(rr)) if rr else float("nan")


def train_triples(triples: np.ndarray, n_entities: int, n_relations: int, *,
                  valid: np.ndarray | None = None, seed: int = 0, progress: bool = False,
                  **hparams: Any):
    """Train TuckER on integer (head, relation, tail) triples and return the trained module.

    ``hparams`` override :data:`CORE_DEFAULTS` (d_e, d_r, dropouts, label_smoothing, lr, lr_decay,
    batch_size, max_epochs, eval_every, patience). With ``valid`` triples, the epoch with the best
    filtered validation tail MRR is kept (early stopping). Deterministic given ``seed``. The module
    has ``probabilities(h, r) -> (n, n_entities)`` and ``fit_info`` (epochs, best validation MRR).

    Example: a KG where relation ``r`` maps ``h`` to ``(h + r) % n``::

        triples = np.array([(h, r, (h + r) % 10) for h in range(10) for r in range(3)])
        model = train_triples(triples, n_entities=10, n_relations=3, max_epochs=300)
        model.probabilities(np.array([4]), np.array([2])).argmax()   # -> 6
    """
    torch = _torch()
    unknown = set(hparams) - set(CORE_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown TuckER hyperparameters {sorted(unknown)}; valid: {sorted(CORE_DEFAULTS)}")
    hp = {**CORE_DEFAULTS, **hparams}
    heads, rels, targets = group_triples(triples, n_entities)
    train_set = np.asarray(triples).reshape(-1, 3)
    with torch.random.fork_rng(devices=[]), torch_threads(hp["threads"]):
        torch.manual_seed(seed)
        model = build_model(n_entities, n_relations, hp["d_e"], hp["d_r"], hp["input_dropout"],
                            hp["hidden_dropout1"], hp["hidden_dropout2"])
        evaluate = None if valid is None or len(valid) == 0 else (lambda m: tail_mrr(m, valid, train_set))
        model.fit_info = fit_one_to_n(
            model, heads, rels, targets, lr=hp["lr"], lr_decay=hp["lr_decay"], batch_size=hp["batch_size"],
            label_smoothing=hp["label_smoothing"], max_epochs=hp["max_epochs"], eval_every=hp["eval_every"],
            patience=hp["patience"], evaluate=evaluate, seed=seed, progress=progress)
    return model


# ---- the reasoners --------------------------------------------------------------------------------

class _TuckERBase(Reasoner):
    """Shared by ``tucker`` and ``tucker-plus``: subclasses say which (head, relation) groups exist and
    how a query's scores are read from the table of probabilities of those groups."""

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        # targets: "frequency" = soft 1-N targets P(tail | head, relation) from the training counts;
        # "set" = the plain KG view (a pair seen once or a hundred times is one triple). With noisy
        # data every pair is seen at least once and "set" loses what the counts say (measured on the
        # synthetic world of tests/test_baselines.py: room MRR 0.75 with "frequency", 0.63 with
        # "set", below Co-Occur's 0.71). alpha: add-alpha smoothing of the prior fallback.
        return {**CORE_DEFAULTS, "targets": "frequency", "alpha": 1.0}

    # subclass interface ---------------------------------------------------------------------------
    def n_relations(self) -> int:
        raise NotImplementedError

    def group_counts(self, train: Dataset) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(heads, relations, tail count rows, head counts) of every (head, relation) seen in train."""
        raise NotImplementedError

    def table_keys(self) -> tuple[np.ndarray, np.ndarray]:
        """(heads, relations) whose probabilities ``predict`` reads, in the order it indexes them."""
        raise NotImplementedError

    def scores(self, queries: QueryBatch) -> np.ndarray:
        raise NotImplementedError

    # shared ---------------------------------------------------------------------------------------
    def _new_model(self):
        c = self.config
        return build_model(self.schema.n_values, self.n_relations(), c["d_e"], c["d_r"], c["input_dropout"],
                           c["hidden_dropout1"], c["hidden_dropout2"])

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False):
        torch = _torch()
        if self.config["targets"] not in ("set", "frequency"):
            raise ModelError(f"{self.name}: targets must be 'set' or 'frequency', not {self.config['targets']!r}")
        t0 = time.perf_counter()
        self.counts = marginal_counts(train)
        heads, rels, tail_counts, head_counts = self.group_counts(train)
        if len(heads) == 0:
            raise ModelError(f"{self.name}: the training data gives no triples to learn from")
        if self.config["targets"] == "set":
            targets = (tail_counts > 0).astype(np.float32)
        else:
            targets = (tail_counts / np.maximum(head_counts[:, None], 1.0)).astype(np.float32)
        evaluate = None
        if valid is not None and len(valid) > 0:
            vq, vtrue, _ = missing_one(valid)

            def evaluate(model) -> float:
                self.model = model
                self._table = None
                return quick_mrr(self.predict(vq), self.schema, vq, vtrue)

        c = self.config
        with torch.random.fork_rng(devices=[]), torch_threads(c["threads"]):
            torch.manual_seed(seed)
            self.model = self._new_model()
            info = fit_one_to_n(self.model, heads, rels, targets, lr=c["lr"], lr_decay=c["lr_decay"],
                                batch_size=c["batch_size"], label_smoothing=c["label_smoothing"],
                                max_epochs=c["max_epochs"], eval_every=c["eval_every"], patience=c["patience"],
                                evaluate=evaluate, seed=seed, progress=progress, desc=self.name)
        self._table = None
        info.pop("history")
        self.fit_info = {**info, "n_train": len(train), "n_groups": int(len(heads)), "seed": seed,
                         "train_seconds": time.perf_counter() - t0}
        return self

    def table(self) -> np.ndarray:
        """Probabilities of every (head, relation) group ``predict`` reads, computed once per model."""
        if getattr(self, "model", None) is None:
            raise ModelError(f"{self.name}: call fit() (or load a model) before predict()")
        if getattr(self, "_table", None) is None:
            h, r = self.table_keys()
            with torch_threads(self.config["threads"]):
                self._table = self.model.probabilities(h, r)
        return self._table

    def prior_scores(self, n: int) -> np.ndarray:
        return np.broadcast_to(self.counts + self.config["alpha"], (n, self.schema.n_values))

    def predict(self, queries: QueryBatch) -> np.ndarray:
        return normalise_rows(self.scores(queries), queries, self.schema)

    def state(self) -> dict[str, np.ndarray]:
        if getattr(self, "model", None) is None:
            raise ModelError(f"{self.name}: nothing to save before fit()")
        out = {f"model.{k}": v.detach().cpu().numpy() for k, v in self.model.state_dict().items()}
        out["counts"] = self.counts
        return out

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        torch = _torch()
        self.counts = np.asarray(tensors["counts"], dtype=np.float64)
        if self.counts.shape != (self.schema.n_values,):
            raise ValueError(f"counts have shape {self.counts.shape}, expected ({self.schema.n_values},)")
        model = self._new_model()
        model.load_state_dict({k[len("model."):]: torch.from_numpy(np.array(v))
                               for k, v in tensors.items() if k.startswith("model.")})
        model.eval()
        self.model, self._table = model, None


class TuckER(_TuckERBase):
    """TuckER on class -> property triples: (class value, target role, value) for every non-class
    value of every training observation, one relation per role. It can only use the class: with a
    known class it ranks the target role's values by TuckER's probabilities; without one (or when
    class is the target) it answers with the prior, like Co-Occur."""

    name = "tucker"
    description = "TuckER on class -> property triples (prior when the class is unknown)"

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {**super().default_config(), "class_role": "class"}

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

    def scores(self, queries: QueryBatch) -> np.ndarray:
        cr, cs = self._class()
        R = self.schema.n_roles
        table = self.table()                                   # row (class c, role t) = c * R + t
        out = np.array(self.prior_scores(len(queries)))
        for i, known in enumerate(queries.known_lists()):
            t = int(queries.target[i])
            cls = known[(known >= cs.start) & (known < cs.stop)] - cs.start
            if len(cls) and t != cr:
                out[i] = table[cls * R + t].mean(0)
        return out


class TuckERPlus(_TuckERBase):
    """TuckER+ (LINK paper): TuckER on binary relations between all ordered pairs of roles, relation
    id ``role_a * n_roles + role_b``; every two values ``u != v`` of a training observation give the
    triple (u, (role(u), role(v)), v). A candidate's score for a query is the average of its binary
    probabilities with each known pair; with no knowns, the prior."""

    name = "tucker-plus"
    description = "TuckER+: TuckER on all role-pair relations, averaged over the known pairs"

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
                cols = role == b
                row = np.where(cols, pair[u], 0.0)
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

    def scores(self, queries: QueryBatch) -> np.ndarray:
        R = self.schema.n_roles
        table = self.table()                                   # row (value u, target t) = u * R + t
        out = np.array(self.prior_scores(len(queries)))
        known, target = queries.known, queries.target
        for s in range(0, len(queries), 512):
            k, t = known[s:s + 512], target[s:s + 512]
            valid = k >= 0
            rows = np.where(valid, k, 0) * R + t[:, None]      # (n, L)
            gathered = table[rows] * valid[:, :, None]         # (n, L, V)
            n_known = valid.sum(1)
            has = n_known > 0
            out[s:s + 512][has] = gathered.sum(1)[has] / n_known[has, None]
        return out
