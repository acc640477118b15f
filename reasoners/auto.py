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

The stored model is the chosen members and their per-role weights: each member's arrays under
``m<i>.`` in one ``weights.safetensors``, their names and configs, the choice and the validation
table in the JSON (``config.members``, ``fit_info.validation``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema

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


class Auto(Reasoner):
    """Picks among reasoner configurations (and their blend) on the KB's own validation objects."""

    card = cards.AUTO

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {"candidates": ",".join(CANDIDATES), "budget": 3.0, "budget_s": 0.0, "tolerance": 0.002,
                "threads": 1, "overrides": {}, "members": None}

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
        self.members: list[Reasoner] = []
        self.weights = np.zeros((schema.n_roles, 0))
        self.rows: dict[str, tuple[list[Reasoner], np.ndarray]] = {}

    # ---- fitting ----------------------------------------------------------------------------------
    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "Auto":
        from .metrics import missing_one

        t0 = time.perf_counter()
        if valid is None or len(valid) == 0:
            train, valid = split_off_valid(train, seed)
        batch, true, row = missing_one(valid)
        if not len(true):
            raise ModelError("auto: the validation split has no observations to choose on")
        objects = np.asarray(valid.object_ids)[row]
        fitted, answers, seconds, skipped = self._fit_candidates(train, valid, batch, seed, progress, t0)
        table, mixes = self._score(fitted, answers, batch, true, objects, seed)
        choice = self._choose(table)
        #: every row of the validation table as (members, per-role weights), for benchmarks; not saved
        self.rows = {n: ([fitted[k] for k in names], w) for n, (names, w) in mixes.items()}
        names, weights = mixes[choice]
        keep = weights.max(0) > 1e-3
        self.members = [fitted[n] for n, k in zip(names, keep) if k]
        w = weights[:, keep]
        self.weights = w / w.sum(1, keepdims=True)
        self.config["members"] = [{"name": m.name, "config": m.config} for m in self.members]
        self.fit_info = {"choice": choice, "validation": table, "members": [m.name for m in self.members],
                         "weights": np.round(self.weights, 4).tolist(), "fit_seconds": seconds,
                         "skipped": skipped, "valid_queries": int(len(true)), "train_rows": len(train),
                         "valid_rows": len(valid), "train_seconds": round(time.perf_counter() - t0, 3)}
        return self

    def _fit_candidates(self, train: Dataset, valid: Dataset, batch: QueryBatch, seed: int, progress: bool,
                        t0: float) -> tuple[dict, dict, dict, dict]:
        from .experts import EXPERT_CONFIG
        from .registry import create, safe_fit, safe_predict

        names = [n for n in CANDIDATES if n in str(self.config["candidates"]).split(",")]
        if any(n in WITH_EXPERTS for n in names):          # the networks' defaults need both experts
            names = list(dict.fromkeys(["lca", "logreg"] + names))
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
            if n != "link-ar" and elapsed + estimate > limit:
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

    def _score(self, fitted: dict, answers: dict, batch: QueryBatch, true: np.ndarray, objects: np.ndarray,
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


def _nll(p: np.ndarray) -> float:
    return float(-np.log(np.maximum(p, 1e-12)).mean())


def _metrics(probs: np.ndarray, true: np.ndarray, batch: QueryBatch, schema: Schema) -> dict[str, float]:
    from .metrics import candidate_mask, realistic_rank

    ranks = realistic_rank(probs, true, candidate_mask(schema, batch))
    return {"mrr": round(float(np.mean(1.0 / ranks)), 5), "nll": round(_nll(probs[np.arange(len(true)), true]), 5)}
