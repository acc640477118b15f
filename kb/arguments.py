"""Checks of the Python API's arguments: ``None`` or a wrong type given to a public method of the
knowledge base ends as one of the project's own errors (a :class:`linkkb.ontology.LinkKBError`)
naming the argument and what it takes, never as a bare ``TypeError`` from deep inside."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from linkkb.ontology import DataFormatError, LinkKBError


def path_arg(value: Any, what: str, error: type[LinkKBError] = DataFormatError) -> Path:
    """``value`` as a :class:`Path`, or ``error`` saying that ``what`` must be a path."""
    if isinstance(value, (str, os.PathLike)) and str(value) != "":
        return Path(value)
    raise error(f"{what} must be a path (a str or pathlib.Path), not {_shown(value)}")


def iterable_arg(value: Any, what: str, takes: str, error: type[LinkKBError] = DataFormatError) -> Iterable:
    """``value`` if it can be iterated (and is not a bare string or mapping), else ``error``
    saying what ``what`` takes."""
    if value is None or isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
        raise error(f"{what} takes {takes}, not {_shown(value)}")
    return value


def mapping_arg(value: Any, what: str, takes: str, error: type[LinkKBError] = DataFormatError) -> Mapping:
    """``value`` if it is a mapping, else ``error`` saying what ``what`` takes."""
    if isinstance(value, Mapping):
        return value
    raise error(f"{what} takes {takes}, not {_shown(value)}")


def _shown(value: Any) -> str:
    return "None" if value is None else f"{type(value).__name__} {value!r}"[:80]
