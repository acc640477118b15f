"""Sampling primitives shared by the world generators (the ontology layer imports nothing of ours, so
these cannot come from ``linkkb.reasoners.numpy_ops``)."""

from __future__ import annotations

from typing import Sequence

import numpy as np


def softmax(z: np.ndarray, axis: int = -1) -> np.ndarray:
    """Softmax along ``axis``, shifted by the maximum for stability."""
    z = z - z.max(axis=axis, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=axis, keepdims=True)


def sigmoid(z: np.ndarray) -> np.ndarray:
    """The logistic function, elementwise."""
    return 1.0 / (1.0 + np.exp(-z))


def nonempty_bernoulli(rng: np.random.Generator, p: np.ndarray) -> list[int]:
    """Indices present under independent Bernoullis ``p``, conditioned on at least one (rejection)."""
    while True:
        hit = np.flatnonzero(rng.random(len(p)) < p)
        if len(hit):
            return hit.tolist()


def sparse_logits(rng: np.random.Generator, cells: Sequence[int], k: int, n_fav: tuple[int, int],
                  strength: tuple[float, float], sd: float) -> np.ndarray:
    """Logits ``cells + (k,)``: each cell favours between n_fav[0] and n_fav[1] random values by
    U(strength), plus N(0, sd) on every logit."""
    cells = tuple(cells)
    z = rng.normal(0.0, sd, cells + (k,))
    flat = z.reshape(-1, k)
    for row in flat:
        m = int(rng.integers(n_fav[0], min(n_fav[1], k) + 1))
        if m:
            row[rng.choice(k, m, replace=False)] += rng.uniform(*strength, m)
    return z
