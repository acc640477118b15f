"""Observations as the KB stores them: value ids checked against the schema, and the shapes a caller
may pass (an :class:`Observation`, a dict of role -> value(s), a JSONL row) made into observations.

Validation happens here, before anything is written, so a bad observation leaves the KB unchanged
and the error names the observation and the nearest valid choices.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Iterable, Mapping, Union

from linkkb.ontology import DataFormatError, Observation, Schema, UnknownRoleError, UnknownValueError

from linkkb.arguments import iterable_arg
from linkkb.facts.rdf import Encoder

ObservationLike = Union[Observation, Mapping[str, Any]]


class ObservationCodec:
    """Value ids of (role, value) pairs under one schema (cached), and validated observations."""

    def __init__(self, schema: Schema) -> None:
        self.schema = schema
        self.encoder = Encoder(schema)
        self._lookup: dict[tuple[str, str], int] = {}
        self._role_of = schema.value_role.tolist()
        self._single = [not r.multi_valued for r in schema.roles]

    def value_id(self, role: str, value: str) -> int:
        """The value id of ``value`` of ``role`` (labels and synonyms resolved); raises naming the nearest."""
        key = (role, value)
        gid = self._lookup.get(key)
        if gid is None:
            gid = self._lookup[key] = self.schema.value_id(role, value)
        return gid

    def encode(self, o: Observation, where: str) -> list[int]:
        """Sorted unique value ids of an observation; raises naming the observation (``where``) on bad input."""
        if not o.pairs:
            raise DataFormatError(f"{where} has no (role, value) pairs")
        lookup = self._lookup
        try:
            ids = sorted({lookup.get(p) or self.value_id(*p) for p in o.pairs})
        except (UnknownRoleError, UnknownValueError) as e:
            e.args = (f"{where}: {e.args[0]}",)
            raise
        role_of, single = self._role_of, self._single
        prev = -1
        for g in ids:
            r = role_of[g]
            if r == prev and single[r]:
                values = [self.schema.value_name(x)[1] for x in ids if role_of[x] == r]
                raise DataFormatError(f"{where}: role {self.schema.roles[r].name!r} is single-valued but has {values}")
            prev = r
        return ids


def as_observations(items: "ObservationLike | Iterable[ObservationLike]", object_id: object = None,
                    time: str | None = None) -> list[Observation]:
    """One or many observation-like items as observations, with ``object_id`` / ``time`` where they have none."""
    single = isinstance(items, (Observation, Mapping, str))
    out = []
    for x in ([items] if single else iterable_arg(items, "observe", "an Observation, a dict of role -> "
                                                        "value(s), or a list of them")):
        if isinstance(x, Observation):
            o = x
        elif isinstance(x, Mapping) and "properties" in x:
            o = Observation.make([tuple(p) for p in x["properties"]], x.get("object_id"), x.get("instance_id"),
                                 x.get("time"), x.get("source"))
        elif isinstance(x, (Mapping, str)):
            o = Observation.make(x)
        else:
            raise DataFormatError(f"cannot observe {type(x).__name__}: give an Observation, a dict of "
                                  "role -> value(s), or a list of them")
        if object_id is not None and o.object_id is None:
            o = replace(o, object_id=str(object_id))
        if time is not None and o.time is None:
            o = replace(o, time=time)
        out.append(o)
    return out
