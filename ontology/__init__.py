"""Vocabulary and data model: roles, values, schemas, and the plain data types.

This layer imports nothing else of linkkb. The errors are imported at once (every layer raises
them); the rest on first use (PEP 562), so that ``import linkkb`` and a command line that fails
early do not pay for numpy.
"""

from __future__ import annotations

import importlib

from .errors import (DataFormatError, LinkKBError, ModelError, QueryError, ReasonerError, SchemaError,
                     UnknownRoleError, UnknownValueError, suggest)

#: Name -> the submodule that defines it, imported when the name is first asked for.
_LAZY = {
    **dict.fromkeys(("PAD", "Dataset", "QueryBatch", "check_disjoint", "encode_queries", "encode_query"), "dataset"),
    "Domain": "domain",
    **dict.fromkeys(("atomic_write", "write_text"), "files"),
    **dict.fromkeys(("read_jsonl", "write_jsonl"), "jsonl"),
    **dict.fromkeys(("Bins", "Role", "Schema", "load_schema", "normalise"), "schema"),
    **dict.fromkeys(("Distribution", "Observation", "Query", "parse_pairs"), "types"),
}

__all__ = ["PAD", "Bins", "DataFormatError", "Dataset", "Distribution", "Domain", "LinkKBError", "ModelError",
           "Observation", "Query", "QueryBatch", "QueryError", "ReasonerError", "Role", "Schema",
           "SchemaError", "UnknownRoleError", "atomic_write", "write_text", "UnknownValueError", "check_disjoint", "encode_queries",
           "encode_query", "load_schema", "normalise", "parse_pairs", "read_jsonl", "suggest", "write_jsonl"]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'linkkb.ontology' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
