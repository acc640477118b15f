"""Observations in a schema's own names: synonyms and aliases resolved, unknown names reported."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

from .errors import UnknownRoleError, UnknownValueError
from .schema import Schema, load_schema
from .types import Observation


def canonicalise(schema: Schema, o: Observation) -> Observation:
    """The observation in the schema's own names (synonyms resolved); raises on unknown names."""
    pairs = tuple(dict.fromkeys(schema.canonical(r, v) for r, v in o.pairs))
    return Observation(pairs, o.object_id, o.instance_id, o.time, o.source, o.iri)


def canonicalise_all(schema: Schema, observations: Sequence[Observation]) -> list[Observation]:
    """Every observation in the schema's own names. Unknown names raise the error of the first one,
    its message listing ALL unknown roles and values found (with counts), so one run shows them all."""
    out, first, unknown = [], None, {}
    names: dict[tuple[str, str], tuple[str, str]] = {}      # each distinct pair is looked up once

    def canonical(pair: tuple[str, str]) -> tuple[str, str]:
        c = names.get(pair)
        if c is None:
            c = names[pair] = schema.canonical(*pair)
        return c

    for o in observations:
        try:
            pairs = tuple(dict.fromkeys(canonical(p) for p in o.pairs))
            out.append(Observation(pairs, o.object_id, o.instance_id, o.time, o.source, o.iri))
        except (UnknownRoleError, UnknownValueError):
            for r, v in o.pairs:
                try:
                    schema.canonical(r, v)
                except UnknownRoleError as e:
                    first = first or e
                    unknown[f"role {r!r}"] = unknown.get(f"role {r!r}", 0) + 1
                except UnknownValueError as e:
                    first = first or e
                    unknown[f"{r}={v!r}"] = unknown.get(f"{r}={v!r}", 0) + 1
    if first is not None:
        listed = ", ".join(f"{k} ({n}x)" for k, n in unknown.items())
        first.args = (f"{first.args[0]}; all {len(unknown)} unknown names in the data: {listed} "
                      "(use --schema infer to build a schema from the data)",)
        raise first
    return out


def schema_for(spec: "str | Path | Schema", observations: Sequence[Observation],
               report: Callable[[str], None] | None = None) -> tuple[Schema, list[Observation]]:
    """Resolve a schema choice for data: ``infer`` builds it from ``observations`` (and tells
    ``report`` what it inferred), anything else goes to ``load_schema``. Returns the schema and the
    observations in its own names (unknown names raise, all of them listed)."""
    if str(spec) == "infer":
        sch = Schema.infer((o.pairs for o in observations), name="inferred")
        if report is not None:
            report(f"inferred {sch.describe()}")
    else:
        sch = load_schema(spec)
    return sch, canonicalise_all(sch, observations)
