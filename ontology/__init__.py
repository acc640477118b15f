"""Vocabulary and data model: roles, values, schemas, and the plain data types.

This layer imports nothing else of linkkb.
"""

from .dataset import PAD, Dataset, QueryBatch, check_disjoint, encode_queries, encode_query
from .domain import Domain
from .errors import (DataFormatError, LinkKBError, ModelError, QueryError, ReasonerError, SchemaError,
                     UnknownRoleError, UnknownValueError, suggest)
from .files import atomic_write, write_text
from .jsonl import read_jsonl, write_jsonl
from .schema import Bins, Role, Schema, load_schema, normalise
from .types import Distribution, Observation, Query, parse_pairs

__all__ = ["PAD", "Bins", "DataFormatError", "Dataset", "Distribution", "Domain", "LinkKBError", "ModelError",
           "Observation", "Query", "QueryBatch", "QueryError", "ReasonerError", "Role", "Schema",
           "SchemaError", "UnknownRoleError", "atomic_write", "write_text", "UnknownValueError", "check_disjoint", "encode_queries",
           "encode_query", "load_schema", "normalise", "parse_pairs", "read_jsonl", "suggest", "write_jsonl"]
