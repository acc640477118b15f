"""Counting baselines: ``cooccur`` (the paper's Co-Occur), ``prior`` and ``random``.

They need no training loop and no torch, so they are the reference every learned reasoner must beat
and the quick stand-ins other tests use. All three follow the ``predict`` contract of
:mod:`linkkb.reasoners.base`: zero outside each query's candidates, rows summing to one.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema

from . import cards
from .base import Reasoner, normalise_rows


def class_role_id(schema: Schema, name: str) -> int:
    """The role Co-Occur conditions on: ``name`` if the schema has it, else the schema's first role
    (custom schemas put their "what is it" role first, as LINK does with ``class``)."""
    return schema.role_id(name) if name in schema.role_names else 0


def marginal_counts(train: Dataset) -> np.ndarray:
    """(n_values,) how many training observations hold each value (a multi-valued role's values each
    count once per observation)."""
    return train.value_counts().astype(np.float64)


class Prior(Reasoner):
    """Marginal frequency of each value in training, ignoring every known pair.

    ``P(v) = (count(v) + alpha) / sum over candidates``; with ``alpha = 0`` exactly the training
    frequencies (values never seen get zero; a row whose candidates were all unseen is uniform).
    """

    card = cards.PRIOR

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "Prior":
        t0 = time.perf_counter()
        self.counts = marginal_counts(train)
        self.fit_info = {"n_train": len(train), "train_seconds": time.perf_counter() - t0}
        return self

    def predict(self, queries: QueryBatch) -> np.ndarray:
        counts = self._require("counts")
        scores = np.broadcast_to(counts + self.config["alpha"], (len(queries), self.schema.n_values))
        return normalise_rows(scores, queries, self.schema)

    def state(self) -> dict[str, np.ndarray]:
        return {"counts": self._require("counts")}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        self.counts = _checked(tensors["counts"], (self.schema.n_values,))

    def _require(self, attr: str) -> np.ndarray:
        if not hasattr(self, attr):
            raise ModelError(f"{self.name}: call fit() (or load a model) before predict()")
        return getattr(self, attr)


class CoOccur(Prior):
    """Co-Occur (LINK paper baseline): ``P(value | class)`` counted over training observations.

    ``P(v | c) = (count(c, v) + alpha) / sum over candidates of (count(c, u) + alpha)``, where
    ``count(c, v)`` is the number of training observations of class ``c`` that hold ``v`` (each value
    of a multi-valued role counts). Every known pair other than the class is ignored: that is the
    point of the baseline.

    It cannot use the class when the class is unknown or is itself the target (the paper: Co-Occur
    cannot predict class). It then falls back to the marginal ``(count(v) + alpha)``, i.e. it answers
    like ``prior``. If several class values are known (a custom multi-valued class role), their
    counts are summed.
    """

    card = cards.COOCCUR

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "CoOccur":
        t0 = time.perf_counter()
        schema = self.schema
        cls_slice = schema.role_slice(class_role_id(schema, self.config["class_role"]))
        table = np.zeros((cls_slice.stop - cls_slice.start, schema.n_values), dtype=np.float64)
        for row in train.rows:
            classes = row[(row >= cls_slice.start) & (row < cls_slice.stop)] - cls_slice.start
            for c in classes:
                table[c, row] += 1.0
        self.table = table
        self.counts = marginal_counts(train)
        self.fit_info = {"n_train": len(train), "train_seconds": time.perf_counter() - t0}
        return self

    def predict(self, queries: QueryBatch) -> np.ndarray:
        table, counts = self._require("table"), self._require("counts")
        cls_slice = self.schema.role_slice(class_role_id(self.schema, self.config["class_role"]))
        n_cls = cls_slice.stop - cls_slice.start
        # one-hot of the known class values (several are summed), zero rows fall back to the marginal
        known = queries.known
        is_cls = (known >= cls_slice.start) & (known < cls_slice.stop)
        onehot = np.zeros((len(queries), n_cls), dtype=np.float64)
        rows, cols = np.nonzero(is_cls)
        np.add.at(onehot, (rows, known[rows, cols] - cls_slice.start), 1.0)
        by_class = onehot @ table
        use_class = (onehot.sum(1) > 0) & (queries.target != class_role_id(self.schema, self.config["class_role"]))
        scores = np.where(use_class[:, None], by_class, counts[None, :]) + self.config["alpha"]
        return normalise_rows(scores, queries, self.schema)

    def state(self) -> dict[str, np.ndarray]:
        return {"table": self._require("table"), "counts": self._require("counts")}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        s = self.schema.role_slice(class_role_id(self.schema, self.config["class_role"]))
        self.table = _checked(tensors["table"], (s.stop - s.start, self.schema.n_values))
        self.counts = _checked(tensors["counts"], (self.schema.n_values,))


class Random(Reasoner):
    """Uniform over each query's candidates: the floor every reasoner must clear. The seed is
    irrelevant (the answer is uniform); the realistic rank turns the all-way tie into the expected
    rank of a random order."""

    card = cards.RANDOM

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False) -> "Random":
        self.fit_info = {"n_train": len(train), "train_seconds": 0.0}
        return self

    def predict(self, queries: QueryBatch) -> np.ndarray:
        return normalise_rows(np.ones((len(queries), self.schema.n_values)), queries, self.schema)


def _checked(array: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Stored counts as float64: of ``shape``, and counts (non-negative), else ``ValueError``."""
    if tuple(array.shape) != shape:
        raise ValueError(f"expected an array of shape {shape}, got {tuple(array.shape)}")
    counts = np.asarray(array, dtype=np.float64)
    if (counts < 0).any():
        raise ValueError(f"counts must be non-negative, but {int((counts < 0).sum())} are negative "
                         f"(smallest {counts.min():g})")
    return counts
