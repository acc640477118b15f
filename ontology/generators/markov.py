"""The matrix exponential the temporal worlds' filters propagate with (``K = expm(Q d)``)."""

from __future__ import annotations

import math

import numpy as np


def expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: Taylor series after scaling, then squaring."""
    norm = float(np.abs(m).sum(1).max()) if m.size else 0.0
    k = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    a = m / (2.0 ** k)
    out, term = np.eye(len(m)), np.eye(len(m))
    for n in range(1, 16):
        term = term @ a / n
        out = out + term
    for _ in range(k):
        out = out @ out
    return out
