"""The LINK RDF model in both directions: observations and predictions to N-Quads lines, RDF files
back to observations, and export.

One situated observation is one node in graph ``<urn:linkkb:observed>``, typed ``lk:Observation``:
``lk:ofObject`` the object, one role property per pair with a value IRI, PROV-O provenance. A
prediction is an ``lk:Prediction`` node in ``<urn:linkkb:predicted>``. Node IRIs, never blank nodes.
"""

from __future__ import annotations

import re
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterable, Sequence
from urllib.parse import quote, unquote

from linkkb.ontology import DataFormatError, Observation, Schema, write_jsonl
from linkkb.ontology import namespaces as ns
from linkkb.ontology.namespaces import (LABEL, MODEL_HASH, REASONER, REASONER_VERSION, XSD_DATETIME, XSD_DOUBLE,
                                        XSD_INTEGER)

from linkkb.store.base import nt_iri, nt_literal

#: Characters kept as they are in IRI segments minted from names (others are percent-encoded).
_SAFE = "'()*!$&+,;=:@~"

_IRI_OK = re.compile(r'^[A-Za-z][A-Za-z0-9+.\-]*:[^\s<>"{}|^`\\]*$')


def check_iri(iri: str) -> str:
    """``iri`` if it is an absolute IRI that is safe to write between ``<>`` in N-Quads and SPARQL;
    :class:`DataFormatError` otherwise (so no caller-given text can break out of a term)."""
    if not isinstance(iri, str) or not _IRI_OK.match(iri):
        raise DataFormatError(f"not a valid absolute IRI: {iri!r}")
    return iri


def segment(name: object) -> str:
    """A name as an IRI segment (percent-encoded where IRIs do not allow the character)."""
    return quote(str(name), safe=_SAFE)


def object_iri(object_id: object) -> str:
    return ns.OBJECT_PREFIX + segment(object_id)


def run_iri(name: str) -> str:
    """The run node of a source name (``perception-3`` -> ``urn:linkkb:run:perception-3``)."""
    return check_iri(name) if name.startswith(ns.RUN_PREFIX) else ns.RUN_PREFIX + segment(name)


def new_iri(prefix: str) -> str:
    """A fresh node IRI (random, so IRIs from different KBs never collide)."""
    return prefix + uuid.uuid4().hex


def now() -> str:
    return format_time(datetime.now(timezone.utc))


def format_time(t: datetime) -> str:
    """UTC, ISO-8601 with a ``Z``: the form of every time the KB stamps itself."""
    t = t.astimezone(timezone.utc) if t.tzinfo else t.replace(tzinfo=timezone.utc)
    text = f"{t.year:04d}-" + t.strftime("%m-%dT%H:%M:%S")
    if t.microsecond:
        text += f".{t.microsecond:06d}"
    return text + "Z"


def normalise_time(text: str | None) -> str | None:
    """An ISO-8601 time in the stored form: a time in UTC (or without a zone, read as UTC) with a
    ``Z``, any other offset kept as given (``+05:30``), so the instant and the local clock the
    observer wrote both survive; raises :class:`DataFormatError` when unreadable."""
    if text is None:
        return None
    try:
        t = datetime.fromisoformat(str(text).strip().replace("Z", "+00:00").replace("z", "+00:00"))
    except (ValueError, OverflowError):
        raise DataFormatError(f"cannot read time {text!r}: use ISO-8601, e.g. 2026-12-12T10:00:00Z") from None
    offset = t.utcoffset()
    if offset is None or not offset:
        return format_time(t)
    return t.isoformat(timespec="microseconds" if t.microsecond else "seconds")


def time_key(text: str) -> str:
    """A sort key of a stored time: the time itself in UTC ``Z`` form (those sort as text)."""
    return text if not text or text.endswith("Z") else format_time(datetime.fromisoformat(text))


class Encoder:
    """Builds the N-Quads lines of observations and predictions for one schema (terms cached)."""

    def __init__(self, schema: Schema) -> None:
        self.schema = schema
        self.value_iris = [ns.value_iri(r, segment(v)) for r, v in schema.value_names]
        self.iri_to_id = {iri: g for g, iri in enumerate(self.value_iris)}
        self.role_iris = [ns.role_iri(r) for r in schema.role_names]
        self.iri_to_role = {iri: i for i, iri in enumerate(self.role_iris)}
        g = nt_iri(ns.OBSERVED_GRAPH)
        self._pairs = [f"{nt_iri(self.role_iris[int(schema.value_role[v])])} {nt_iri(iri)} {g} .\n"
                       for v, iri in enumerate(self.value_iris)]
        self._obs_type = f"{nt_iri(ns.RDF_TYPE)} {nt_iri(ns.OBSERVATION)} {g} .\n"
        self._of = nt_iri(ns.OF_OBJECT)
        self._iid = nt_iri(ns.INSTANCE_ID)
        self._by = nt_iri(ns.PROV_GENERATED_BY)
        self._at = nt_iri(ns.PROV_GENERATED_AT)
        self._g = g

    def observation(self, node: str, value_ids: Iterable[int], object_id: str, instance_id: str | None,
                    time: str | None, run: str, extra: Sequence[tuple[str, str, str]] = ()) -> str:
        """The N-Quads text of one observation node (value ids already validated) with its
        ``extra`` triples (N-Triples terms; an empty subject is the node). An untimed observation
        (``time`` None) gets no ``prov:generatedAtTime``: the KB never invents a time."""
        s, g = f"<{node}> ", self._g
        iid = f"{s}{self._iid} {nt_literal(instance_id)} {g} .\n" if instance_id is not None else ""
        at = f"{s}{self._at} {nt_literal(time, XSD_DATETIME)} {g} .\n" if time is not None else ""
        pairs = self._pairs
        more = [f"{t + ' ' if t else s}{p} {o} {g} .\n" for t, p, o in extra]
        return "".join([f"{s}{self._obs_type}{s}{self._of} <{object_iri(object_id)}> {g} .\n{iid}",
                        *[s + pairs[v] for v in value_ids], *more, f"{s}{self._by} <{run}> {g} .\n{at}"])

    def decode_parts(self, node: str, props: Sequence[tuple[str, object]]
                     ) -> tuple[list[int], str | None, str | None, str | None, str | None]:
        """(sorted value ids, object id, instance id, time, source) of an observation node's
        (predicate, object) list."""
        ids, object_id, instance_id, time, source = set(), None, None, None, None
        for p, o in props:
            if p == ns.OF_OBJECT:
                object_id = strip_prefix(str(o), ns.OBJECT_PREFIX)
            elif p == ns.INSTANCE_ID:
                instance_id = str(o)
            elif p == ns.PROV_GENERATED_AT:
                time = str(o)
            elif p == ns.PROV_GENERATED_BY:
                source = strip_prefix(str(o), ns.RUN_PREFIX)
            elif p in self.iri_to_role:
                gid = self.iri_to_id.get(str(o))
                if gid is None:
                    raise DataFormatError(f"observation <{node}> has {o!r} for {p}: not a value of the KB's schema")
                ids.add(gid)
        return sorted(ids), object_id, instance_id, time, source

    def decode(self, node: str, props: Sequence[tuple[str, object]]) -> Observation:
        """An observation node's (predicate, object) list back into an Observation (schema names)."""
        ids, object_id, instance_id, time, source = self.decode_parts(node, props)
        return Observation(tuple(self.schema.value_name(g) for g in ids), object_id, instance_id, time, source, node)

    def prediction(self, node: str, about: str, value_ids: Sequence[int], prob: float, rank: int,
                   run: str, time: str) -> list[str]:
        """The lines of one lk:Prediction node (several value ids for a joint prediction)."""
        s, g = nt_iri(node), nt_iri(ns.PREDICTED_GRAPH)
        lines = [f"{s} {nt_iri(ns.RDF_TYPE)} {nt_iri(ns.PREDICTION)} {g} .\n",
                 f"{s} {nt_iri(ns.ABOUT)} {nt_iri(about)} {g} .\n"]
        for v in value_ids:
            role = self.role_iris[int(self.schema.value_role[v])]
            lines.append(f"{s} {nt_iri(ns.PRED_ROLE)} {nt_iri(role)} {g} .\n")
            lines.append(f"{s} {nt_iri(ns.PRED_VALUE)} {nt_iri(self.value_iris[v])} {g} .\n")
        lines.append(f"{s} {nt_iri(ns.PROBABILITY)} {nt_literal(repr(float(prob)), XSD_DOUBLE)} {g} .\n")
        lines.append(f"{s} {nt_iri(ns.RANK)} {nt_literal(int(rank), XSD_INTEGER)} {g} .\n")
        lines.append(f"{s} {nt_iri(ns.PROV_GENERATED_BY)} {nt_iri(run)} {g} .\n")
        lines.append(f"{s} {nt_iri(ns.PROV_GENERATED_AT)} {nt_literal(time, XSD_DATETIME)} {g} .\n")
        return lines


@dataclass(frozen=True)
class Run:
    """Provenance of a batch of facts: who made them. For predictions: the reasoner, its version,
    the hash of its model file and the evidence (value IRIs) the answer was conditioned on."""

    iri: str
    label: str = ""
    reasoner: str = ""
    version: str = ""
    model_hash: str = ""
    evidence: tuple[str, ...] = ()

    def lines(self, graph: str) -> list[str]:
        s, g = nt_iri(self.iri), nt_iri(graph)
        types = [ns.PROV_ACTIVITY] + ([ns.RUN] if self.reasoner else [])
        out = [f"{s} {nt_iri(ns.RDF_TYPE)} {nt_iri(t)} {g} .\n" for t in types]
        for prop, text in ((LABEL, self.label), (REASONER, self.reasoner), (REASONER_VERSION, self.version),
                           (MODEL_HASH, self.model_hash)):
            if text:
                out.append(f"{s} {nt_iri(prop)} {nt_literal(text)} {g} .\n")
        out.extend(f"{s} {nt_iri(ns.KNOWN)} {nt_iri(v)} {g} .\n" for v in self.evidence)
        return out


def observation_placement(o: Observation, runs: dict[str, Run], batch_run: Run
                          ) -> tuple[str, object, Run, str | None]:
    """Where an observation goes in the store: its node IRI (its own, else a fresh one), its object
    id (else the node's last segment), its provenance run (one per ``source``, created in ``runs``
    on first use, else ``batch_run``) and its time in the stored form (None for an untimed one: the
    time of an import is not the time of a sighting). Shared by ``observe`` and the streaming
    import, so both place an observation the same way."""
    node = o.iri or new_iri(ns.OBS_PREFIX)
    if o.source and o.source not in runs:
        runs[o.source] = Run(run_iri(o.source), label=o.source)
    run = runs[o.source] if o.source else batch_run
    obj = o.object_id if o.object_id is not None else node.rsplit(":", 1)[-1]
    return node, obj, run, normalise_time(o.time)


def strip_prefix(text: str, prefix: str) -> str:
    """``text`` without ``prefix``, percent-decoded (an IRI minted by :func:`segment` back to its name)."""
    return unquote(text[len(prefix):]) if text.startswith(prefix) else text


# ---- export -------------------------------------------------------------------------------------
def export_jsonl(observations: Iterable[Observation], path: str | Path) -> int:
    """Observations as role-value JSON Lines; returns how many."""
    return write_jsonl(path, observations)


EXPORT_FORMATS = ("nq", "trig", "ttl", "nt", "jsonl")
_EXPORT_ALIASES = {"turtle": "ttl", "nquads": "nq", "n-quads": "nq", "ntriples": "nt", "n-triples": "nt"}


def export_format(path: str | Path, format: str | None = None) -> str:
    """The export format of a path: ``format`` if given, else from the suffix. An unknown format
    (``.jsonld``, ``.xyz``, no suffix) is an error listing the known ones."""
    from linkkb.ontology import suggest

    given = format if format else Path(path).suffix
    f = str(given).lower().lstrip(".")
    f = _EXPORT_ALIASES.get(f, f)
    if f in EXPORT_FORMATS:
        return f
    near = suggest(f, EXPORT_FORMATS) if f else []
    what = f"export format {given!r}" if format else (f"export format {f!r} (the suffix of {Path(path).name})"
                                                       if f else f"export format for {Path(path).name} (no suffix)")
    raise DataFormatError(f"unknown {what}; known formats: {', '.join(EXPORT_FORMATS)} (name the file so, or "
                          f"give --format)" + (f"; did you mean {near[0]!r}?" if near else ""))
