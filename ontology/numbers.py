"""Checks of numeric arguments: a seed, a count, a fraction given to any public entry point (the
command line's argparse types and the Python API use the same ones), so a wrong value ends as one
of the project's own errors naming the argument and what it takes, never a traceback from numpy.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any

from .errors import DataFormatError, LinkKBError

#: numpy's generators take seeds in [0, 2**32) when given as one int through the code's ``[seed, i]`` lists
MAX_SEED = 2**32 - 1


def _shown(value: Any) -> str:
    return "None" if value is None else f"{type(value).__name__} {value!r}"[:80]


def int_arg(value: Any, what: str, minimum: int | None = None, maximum: int | None = None,
            error: type[LinkKBError] = DataFormatError) -> int:
    """``value`` as an int within ``[minimum, maximum]``, or ``error`` naming ``what``. Booleans and
    floats are refused (``seed=True``, ``seed=1.5``); a float with an integral value is not special."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise error(f"{what} must be a whole number, not {_shown(value)}")
    n = int(value)
    if (minimum is not None and n < minimum) or (maximum is not None and n > maximum):
        lo = "" if minimum is None else f">= {minimum}"
        hi = "" if maximum is None else f"<= {maximum}"
        raise error(f"{what} must be {' and '.join(x for x in (lo, hi) if x)}, not {n}")
    return n


def seed_arg(value: Any, what: str = "seed", error: type[LinkKBError] = DataFormatError) -> int:
    """A random seed: a whole number in ``[0, 2**32)``."""
    return int_arg(value, what, 0, MAX_SEED, error)


def float_arg(value: Any, what: str, low: float | None = None, high: float | None = None,
              low_open: bool = False, high_open: bool = False,
              error: type[LinkKBError] = DataFormatError) -> float:
    """``value`` as a finite float within the bounds (open where said), or ``error`` naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(float(value)):
        raise error(f"{what} must be a finite number, not {_shown(value)}")
    x = float(value)
    below = low is not None and (x <= low if low_open else x < low)
    above = high is not None and (x >= high if high_open else x > high)
    if below or above:
        lo = "" if low is None else f"{'>' if low_open else '>='} {low:g}"
        hi = "" if high is None else f"{'<' if high_open else '<='} {high:g}"
        raise error(f"{what} must be {' and '.join(s for s in (lo, hi) if s)}, not {x:g}")
    return x
