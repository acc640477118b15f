"""A third-party linkkb reasoner: naive Bayes over the known pairs.

``P(v | k_1..k_n) ~ P(v) * prod_i P(k_i | v)``, with every probability counted in the training data
and add-alpha smoothed. Unlike Co-Occur it uses every known pair, not only the class; unlike the
transformers it assumes the knowns are independent given the answer. It trains in milliseconds,
so it is a useful sanity check for a new data set.

The module is the plugin: ``pyproject.toml`` names it in the entry-point group ``linkkb.reasoners``
and linkkb calls :func:`linkkb_reasoners` below.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from linkkb.ontology import Dataset, ModelError, QueryBatch
from linkkb.reasoners.base import Reasoner, softmax_rows
from linkkb.reasoners.hookspec import hookimpl

__version__ = "0.1.0"


class NaiveBayes(Reasoner):
    """Naive Bayes: P(v) * prod over known pairs k of P(k | v), counted in training."""

    name = "naive-bayes"
    description = "naive Bayes over all known pairs (example third-party plugin)"
    version = __version__

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        return {"alpha": 0.5}

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0,
            progress: bool = False) -> "NaiveBayes":
        V = self.schema.n_values
        pair = np.zeros((V, V))
        for row in train.rows:               # row: sorted value ids of one observation
            pair[np.ix_(row, row)] += 1.0
        self.pair = pair                     # pair[v, u]: observations holding both v and u
        self.count = np.diag(pair).copy()    # count[v]: observations holding v
        self.n = float(len(train))
        self.fit_info = {"n_train": len(train)}
        return self

    def predict(self, queries: QueryBatch) -> np.ndarray:
        if not hasattr(self, "pair"):
            raise ModelError(f"{self.name}: call fit() (or load a model) before predict()")
        a = self.config["alpha"]
        role = self.schema.value_role
        role_size = np.bincount(role, minlength=self.schema.n_roles).astype(np.float64)
        log_prior = np.log(self.count + a) - np.log(self.n + a * len(self.count))
        logits = np.tile(log_prior, (len(queries), 1))
        for i, known in enumerate(queries.known_lists()):
            for u in known:                  # log P(u | v) for every candidate v at once
                logits[i] += np.log(self.pair[:, u] + a) - np.log(self.count + a * role_size[role[u]])
        return softmax_rows(logits, queries, self.schema)   # zero outside candidates, rows sum to 1

    # save/load: the counts are the model (linkkb writes them to weights.safetensors)
    def state(self) -> dict[str, np.ndarray]:
        return {"pair": self.pair, "n": np.array([self.n])}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        self.pair = np.asarray(tensors["pair"], dtype=np.float64)
        self.count = np.diag(self.pair).copy()
        self.n = float(tensors["n"][0])


@hookimpl
def linkkb_reasoners() -> list:
    """The reasoner classes this plugin contributes."""
    return [NaiveBayes]
