"""``auto``: the reasoner chosen on the KB's own validation objects, within a time budget.

Why: which reasoner (and which training recipe) answers best depends on the data. On one family of
worlds the networks' defaults beat the paper's recipe, on another the recipe wins, and a per-role
logistic regression is level with both on a third; nothing chosen on our worlds carries to a user's.
``auto`` makes the choice on the user's data, the way a careful user would: on objects held out of
training.

How: it fits the candidates on the training objects, cheapest first (``lca``, ``logreg`` as the
networks' expert, then the ``link-ar`` and ``link-ae`` networks and the paper recipe
``link-ae-paper``), and answers every missing-one query of the validation objects with each. The
rows of the validation table are

- each candidate as it would be trained alone (``link-ar`` and ``link-ae`` with their default
  experts: ``lca`` and ``logreg`` mixed in with the weights their own rule picks on validation);
- ``blend``: per-role mixture weights over every fitted member, fitted for the validation NLL
  (``linkkb.reasoners.blend``) and scored cross-fitted (weights from one half of the validation
  objects answer the other half), so that the blend is not scored on the queries that fitted it.

The winner has the best validation MRR; the blend is taken instead when its MRR is within
``tolerance`` of the winner's and its NLL is lower (its probabilities are the calibrated ones). The
time budget: ``budget`` is a multiple of what ``link-ar`` (its network and experts) took to train,
``budget_s`` an absolute cap in seconds (0: none); ``overrides`` maps a candidate to config keys of
its own (``{"link-ar": {"d_model": 64}}``); a network that would not finish within the budget
(judged by the ``link-ar`` network's time times ``COST``) is skipped, and the budget left is passed
to each network's own ``budget_s`` so it stops in time. Every skip is recorded.

Folds: with ``folds`` K > 1 the training and validation objects are cut into K folds by object and
every candidate is fitted K times, each fold validating once, so that the choice and the blend
weights rest on every object instead of a held-out 15% (a small KB validates on a dozen objects),
and no object is kept out of training. The validation table is over the pooled out-of-fold
answers; each chosen member answers as the mean of its K fold models. The first fold's budget
decides which candidates run; the budget holds per fold, so K folds take about K times as long.
The default, ``folds=0``, takes 3 folds on a small KB (fewer than ``SMALL_KB`` training and
validation objects), where training is cheap and one split's choice is noisiest, and one split above.

The stored model is the chosen members and their per-role weights: each member's arrays under
``m<i>.`` in one ``weights.safetensors``, their names and configs, the choice and the validation
table in the JSON (``config.members``, ``fit_info.validation``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from linkkb.ontology import PAD, Dataset, ModelError, QueryBatch, Schema

from . import blend, cards
from .base import Reasoner, normalise_rows, split_off_valid

#: candidates in the order they are fitted (cheapest first); networks are trained without experts
#: and mixed with the shared ``lca`` / ``logreg`` fits as their defaults would be
CANDIDATES = ("lca", "logreg", "link-ar", "link-ae", "link-ae-paper")
NETWORKS = ("link-ar", "link-ae", "link-ae-paper")
WITH_EXPERTS = ("link-ar", "link-ae")         # whose defaults mix lca + logreg in
#: a network's training time as a multiple of the link-ar network's, to judge whether it fits the
#: budget before it starts (a network overruns its own ``budget_s`` by up to one validation period);
#: from the side-by-side training times that benchmarks/auto_select.py records (docs/worlds.md)
COST = {"link-ar": 1.0, "link-ae": 0.8, "link-ae-paper": 2.5}
#: ``folds=0``: a KB whose training and validation data hold fewer objects than this is small, and is
#: cross-validated in this many folds by object (on DEV worlds of both constructions 3 folds lowered
#: the test NLL on nearly every world and left the MRR about level; they cost about 3x the time,
#: which on a KB this small is minutes: ``experiments/auto-folds-dev.txt``)
SMALL_KB = 80
SMALL_FOLDS = 3


class Auto(Reasoner):
    """Picks among reasoner configurations (and their blend) on the KB's own validation objects."""

    card = cards.AUTO

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        names = [n for n in str(self.config["candidates"]).split(",") if n]
        unknown = [n for n in names if n not in CANDIDATES]
        if unknown or not names:
            raise ModelError(f"auto: candidates must be among {', '.join(CANDIDATES)}, not {unknown or names}")
        over = self.config["overrides"]
        if not isinstance(over, dict) or not set(over) <= set(CANDIDATES) or \
                not all(isinstance(v, dict) for v in over.values()):
            raise ModelError(f"auto: overrides must map candidate names ({', '.join(CANDIDATES)}) to config "
                             f"dicts, not {over!r}")
        for key in ("budget", "budget_s", "tolerance"):
            v = self.config[key]
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not np.isfinite(v) or v < 0:
                raise ModelError(f"auto: {key} must be a number >= 0, not {v!r}")
        k = self.config["folds"]
        if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k <= 10:
            raise ModelError(f"auto: folds must be a whole number from 0 (3 on a small KB, else 1) to 10, "
                             f"not {k!r}")
        self.members: list[Reasoner] = []
        self.weights = np.zeros((schema.n_roles, 0))
        self.rows: dict[str, tuple[list[Reasoner], np.ndarray]] = {}

    # ---- fitting ----------------------------------------------------------------------------------
    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "Auto":
        t0 = time.perf_counter()
        if valid is None or len(valid) == 0:
            train, valid = split_off_valid(train, seed)
        folds = object_folds(train, valid, fold_count(int(self.config["folds"]), train, valid), seed)
        fitted: list[dict[str, Reasoner]] = []
        parts: list[tuple[QueryBatch, np.ndarray, np.ndarray, dict[str, np.ndarray]]] = []
        seconds: dict[str, float] = {}
        skipped: dict[str, str] = {}
        names: list[str] | None = None                   # the first fold's candidates, then every fold's
        for tr, va in folds:
            batch, true, objects = validation_queries(va)
            f, answers, secs, skip = self._fit_candidates(tr, va, batch, seed, progress, time.perf_counter(), names)
            names = list(f)
            fitted.append(f)
            parts.append((batch, true, objects, answers))
            skipped.update(skip)
            for n, v in secs.items():
                seconds[n] = round(seconds.get(n, 0.0) + v, 3)
        batch, true, objects, answers = _concatenate(parts)
        table, mixes = self._score(answers, batch, true, objects, seed)
        choice = self._choose(table)
        K = len(folds)
        #: every row of the validation table as (members, per-role weights), for benchmarks; not saved;
        #: with folds, a member is the mean of its fold models (each weighs 1 / folds of its weight)
        self.rows = {n: ([f[m] for m in ms for f in fitted], np.repeat(w, K, axis=1) / K)
                     for n, (ms, w) in mixes.items()}
        members, weights = self.rows[choice]
        keep = weights.max(0) > 1e-3
        self.members = [m for m, kept in zip(members, keep) if kept]
        w = weights[:, keep]
        self.weights = w / w.sum(1, keepdims=True)
        self.config["members"] = [{"name": m.name, "config": m.config} for m in self.members]
        self.fit_info = {"choice": choice, "validation": table, "members": [m.name for m in self.members],
                         "weights": np.round(self.weights, 4).tolist(), "fit_seconds": seconds,
                         "skipped": skipped, "folds": K, "valid_queries": int(len(true)),
                         "train_rows": len(train), "valid_rows": len(valid),
                         "train_seconds": round(time.perf_counter() - t0, 3)}
        if K > 1:                              # what a caller can quote: every object validated once
            self.fit_info["out_of_fold"] = {"folds": K, "queries": int(len(true)), "mrr": table[choice]["mrr"]}
        return self

    def _fit_candidates(self, train: Dataset, valid: Dataset, batch: QueryBatch, seed: int, progress: bool,
                        t0: float, only: list[str] | None = None) -> tuple[dict, dict, dict, dict]:
        """Fit the candidates the budget allows (``only``: exactly these, as a first fold chose) and
        answer ``batch`` with each."""
        from .experts import EXPERT_CONFIG
        from .registry import create, safe_fit, safe_predict

        names = [n for n in CANDIDATES if n in str(self.config["candidates"]).split(",")]
        if any(n in WITH_EXPERTS for n in names):          # the networks' defaults need both experts
            names = list(dict.fromkeys(["lca", "logreg"] + names))
        if only is not None:
            names = [n for n in names if n in only]
        fitted: dict[str, Reasoner] = {}
        answers: dict[str, np.ndarray] = {}
        seconds: dict[str, float] = {}
        skipped: dict[str, str] = {}
        cap = float(self.config["budget_s"]) or float("inf")
        for n in names:
            elapsed = time.perf_counter() - t0
            limit = cap
            if "link-ar" in seconds and self.config["budget"]:
                limit = min(cap, float(self.config["budget"]) * (seconds["link-ar"] + seconds.get("lca", 0.0)
                                                                + seconds.get("logreg", 0.0)))
            estimate = COST[n] * seconds.get("link-ar", 0.0) if n in NETWORKS else 0.0
            if only is None and n != "link-ar" and elapsed + estimate > limit:
                skipped[n] = f"time budget: {elapsed:.0f} s spent, about {estimate:.0f} s more, limit {limit:.0f} s"
                continue
            cfg: dict[str, Any] = {**EXPERT_CONFIG.get(n, {}), **dict(self.config["overrides"]).get(n, {})}
            if n in NETWORKS:
                cfg.update(expert=False, threads=int(self.config["threads"]))
                if np.isfinite(limit):
                    cfg["budget_s"] = max(1.0, limit - elapsed)
            start = time.perf_counter()
            model = safe_fit(create(n, self.schema, **cfg), train, valid, seed=seed, progress=progress)
            answers[n] = safe_predict(model, batch)
            fitted[n] = model
            seconds[n] = round(time.perf_counter() - start, 3)
        return fitted, answers, seconds, skipped

    def _score(self, answers: dict, batch: QueryBatch, true: np.ndarray, objects: np.ndarray,
               seed: int) -> tuple[dict[str, dict[str, float]], dict[str, tuple[list[str], np.ndarray]]]:
        """The validation table (MRR, NLL per row) and each row's members with per-role weights."""
        from .experts import weight_grid

        roles = batch.target
        nr = self.schema.n_roles
        rows = np.arange(len(true))
        table: dict[str, dict[str, float]] = {}
        mixes: dict[str, tuple[list[str], np.ndarray]] = {}
        wanted = [n for n in CANDIDATES if n in str(self.config["candidates"]).split(",")]
        for n in wanted:
            if n not in answers:
                continue
            names, w = [n], np.ones((nr, 1))
            if n in WITH_EXPERTS:
                # the default's own rule: a grid of expert weights, kept where the NLL drops >= 0.5%
                p_true = [answers[k][rows, true] for k in (n, "lca", "logreg")]
                best, best_nll = (0.0, 0.0), _nll(p_true[0])
                for g in weight_grid(2):
                    v = _nll((1 - sum(g)) * p_true[0] + g[0] * p_true[1] + g[1] * p_true[2])
                    if v < best_nll:
                        best, best_nll = g, v
                if best_nll > (1.0 - 0.005) * _nll(p_true[0]):
                    best = (0.0, 0.0)
                names, w = [n, "lca", "logreg"], np.tile([1 - sum(best), *best], (nr, 1))
            mixes[n] = (names, w)
            table[n] = _metrics(blend.apply([answers[k] for k in names], roles, w), true, batch, self.schema)
        pool = [n for n in CANDIDATES if n in answers]
        if len(pool) > 1:
            probs = [answers[k] for k in pool]
            table["blend"] = _metrics(blend.crossfit(probs, true, roles, objects, nr, seed), true, batch, self.schema)
            p_true = np.stack([p[rows, true] for p in probs], axis=1)
            mixes["blend"] = (pool, blend.role_weights(p_true, roles, nr))
        return table, mixes

    def _choose(self, table: dict[str, dict[str, float]]) -> str:
        best = max(table, key=lambda n: (table[n]["mrr"], -table[n]["nll"]))
        b = table.get("blend")
        if b is not None and best != "blend" and b["mrr"] >= table[best]["mrr"] - float(self.config["tolerance"]) \
                and b["nll"] < table[best]["nll"]:
            return "blend"
        return best

    # ---- answering --------------------------------------------------------------------------------
    def predict(self, queries: QueryBatch) -> np.ndarray:
        if not self.members:
            raise ModelError("auto: predict() before fit()")
        from .registry import safe_predict

        probs = [safe_predict(m, queries) for m in self.members]
        return normalise_rows(blend.apply(probs, queries.target, self.weights), queries, self.schema)

    # ---- persistence ------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        if not self.members:
            raise ModelError("auto: nothing to save before fit()")
        out = {f"m{i}.{k}": v for i, m in enumerate(self.members) for k, v in m.state().items()}
        out["auto.weights"] = np.asarray(self.weights, dtype=np.float64)
        return out

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        from .registry import create

        specs = self.config.get("members") or []
        w = np.asarray(tensors.get("auto.weights", np.zeros((0, 0))), dtype=np.float64)
        if not specs or w.shape != (self.schema.n_roles, len(specs)) or not np.all(np.isfinite(w)) \
                or w.min() < 0 or not np.allclose(w.sum(1), 1.0, atol=1e-6):
            raise ValueError(f"auto: weights of shape {w.shape} are not one row of {len(specs)} non-negative "
                             f"weights summing to 1 per role")
        members = []
        for i, spec in enumerate(specs):
            m = create(spec["name"], self.schema, **spec["config"])
            pre = f"m{i}."
            m.load_state({k[len(pre):]: v for k, v in tensors.items() if k.startswith(pre)})
            members.append(m)
        self.members, self.weights = members, w


def fold_count(folds: int, train: Dataset, valid: Dataset) -> int:
    """``folds`` as given, or for 0: ``SMALL_FOLDS`` where the training and validation data hold fewer
    than ``SMALL_KB`` objects (a validation split of a dozen objects), else one split."""
    if folds:
        return folds
    n = len(set(train.object_ids.tolist()) | set(valid.object_ids.tolist()))
    return SMALL_FOLDS if 2 * SMALL_FOLDS <= n < SMALL_KB else 1


def object_folds(train: Dataset, valid: Dataset, folds: int, seed: int) -> list[tuple[Dataset, Dataset]]:
    """(training, validation) pairs to choose on: ``train`` and ``valid`` themselves for one fold; for
    ``folds`` > 1 the objects of both, shuffled with ``seed`` and cut into that many folds, each
    fold validating once and the others training (every object is validated once)."""
    if folds == 1:
        return [(train, valid)]
    pool = Dataset(train.schema, list(train.rows) + list(valid.rows),
                   np.concatenate([train.object_ids, valid.object_ids]),
                   np.concatenate([train.instance_ids, valid.instance_ids]), train.name, "train")
    objects = np.array(sorted(set(pool.object_ids.astype(str).tolist())), dtype=object)
    if len(objects) < 2 * folds:
        raise ModelError(f"auto: {folds} folds need at least {2 * folds} objects; these data have {len(objects)}")
    order = objects[np.random.default_rng([seed, 0xF01D]).permutation(len(objects))]
    fold_of = {o: i % folds for i, o in enumerate(order)}
    which = np.array([fold_of[o] for o in pool.object_ids.astype(str)])
    return [(pool.subset(np.flatnonzero(which != k), "train"), pool.subset(np.flatnonzero(which == k), "valid"))
            for k in range(folds)]


def validation_queries(valid: Dataset) -> tuple[QueryBatch, np.ndarray, np.ndarray]:
    """The missing-one queries of ``valid``, their true values and each query's object."""
    from .metrics import missing_one

    batch, true, row = missing_one(valid)
    if not len(true):
        raise ModelError("auto: the validation split has no observations to choose on")
    return batch, true, np.asarray(valid.object_ids)[row]


def _concatenate(parts: list[tuple[QueryBatch, np.ndarray, np.ndarray, dict[str, np.ndarray]]]
                 ) -> tuple[QueryBatch, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The folds' validation queries, truths, objects and every candidate's answers as one set."""
    if len(parts) == 1:
        return parts[0]
    width = max(b.known.shape[1] for b, *_ in parts)
    known = np.concatenate([np.pad(b.known, ((0, 0), (0, width - b.known.shape[1])), constant_values=PAD)
                            for b, *_ in parts])
    batch = QueryBatch(known, np.concatenate([b.target for b, *_ in parts]))
    answers = {n: np.concatenate([a[n] for *_, a in parts]) for n in parts[0][3]}
    return batch, np.concatenate([t for _, t, _, _ in parts]), np.concatenate([o for _, _, o, _ in parts]), answers


def _nll(p: np.ndarray) -> float:
    return float(-np.log(np.maximum(p, 1e-12)).mean())


def _metrics(probs: np.ndarray, true: np.ndarray, batch: QueryBatch, schema: Schema) -> dict[str, float]:
    from .metrics import candidate_mask, realistic_rank

    ranks = realistic_rank(probs, true, candidate_mask(schema, batch))
    return {"mrr": round(float(np.mean(1.0 / ranks)), 5), "nll": round(_nll(probs[np.arange(len(true)), true]), 5)}
