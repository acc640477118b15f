"""Errors that name the problem and, where possible, the nearest valid choices."""

from __future__ import annotations

import difflib
from typing import Iterable


class LinkKBError(Exception):
    """Base class of every error linkkb raises on purpose."""


def suggest(name: str, choices: Iterable[str], n: int = 3) -> list[str]:
    """The valid names closest to ``name`` (``glas`` -> ``glass``)."""
    choices = list(choices)
    lowered = {c.lower(): c for c in choices}
    hits = difflib.get_close_matches(name.lower(), list(lowered), n=n, cutoff=0.5)
    return [lowered[h] for h in hits]


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """``"; did you mean 'x' or 'y'?"`` for the choices nearest ``name``, or "" when none is near."""
    near = suggest(name, choices)
    return f"; did you mean {' or '.join(repr(c) for c in near)}?" if near else ""


class UnknownRoleError(LinkKBError, KeyError):
    """A role name that the schema does not have."""

    def __init__(self, role: str, choices: Iterable[str], schema: str = "") -> None:
        self.role, self.choices = role, list(choices)
        where = f" in schema {schema!r}" if schema else ""
        super().__init__(f"unknown role {role!r}{where}{did_you_mean(role, self.choices)}")

    def __str__(self) -> str:  # KeyError would quote the message
        return self.args[0]


class UnknownValueError(LinkKBError, KeyError):
    """A value that its role does not have."""

    def __init__(self, role: str, value: str, choices: Iterable[str]) -> None:
        self.role, self.value, self.choices = role, value, list(choices)
        super().__init__(f"unknown value {value!r} for role {role!r}{did_you_mean(value, self.choices)}")

    def __str__(self) -> str:
        return self.args[0]


class SchemaError(LinkKBError, ValueError):
    """A schema file or schema choice that cannot be used."""


class DataFormatError(LinkKBError, ValueError):
    """Input data that is malformed; the message names the file and line where it can."""


class QueryError(LinkKBError, ValueError):
    """A query that cannot be answered as asked (e.g. a target that is also known)."""


class ModelError(LinkKBError, ValueError):
    """A model folder that is missing, corrupt, or made for another schema."""


class ReasonerError(LinkKBError, RuntimeError):
    """A reasoner that is unknown, broken, or not applicable to the data."""
