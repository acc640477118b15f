"""Reading the observed facts back: observations in time order, an object's history, the training
:class:`Dataset`, and the KB's counts (``linkkb stats``).

Observations come back oldest first; ties on time are broken by instance id (numbers in numeric
order), then node IRI, so every store returns the same order and a dataset is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from linkkb.ontology import Dataset, Observation
from linkkb.ontology import namespaces as ns

from linkkb.facts.rdf import export_format, export_jsonl, object_iri, time_key

if TYPE_CHECKING:
    from linkkb.facts.core import Facts


@dataclass
class RoleStats:
    """Use of one role: observations holding it, distinct values used, values in the schema."""

    role: str
    observations: int
    values_used: int
    values: int


@dataclass
class KBStats:
    """Counts of a knowledge base (``linkkb stats``)."""

    observations: int
    objects: int
    triples: int
    observed_triples: int
    predicted_triples: int
    predictions: int
    store: str
    schema: str
    roles: list[RoleStats] = field(default_factory=list)


@dataclass
class Record:
    """One stored observation as value ids plus its object, instance, time and source."""

    node: str
    ids: list[int]
    object_id: str
    instance_id: str | None
    time: str
    source: str | None


def natural_key(text: str | None) -> tuple:
    """A sort key that orders instance ids as numbers when they are digits, else as text, None first."""
    if text is None:
        return (0, 0, "")
    return (1, int(text), "") if text.isdigit() else (2, 0, text)


def records(facts: "Facts", object_id: object = None) -> list[Record]:
    """The stored observations (of one object when given) as records, oldest first."""
    props: dict[str, list] = {}
    typed: set[str] = set()
    if object_id is None:
        triples = facts.store.triples(ns.OBSERVED_GRAPH)
    else:
        rows = facts.store.query(f"SELECT ?s ?p ?o WHERE {{ GRAPH <{ns.OBSERVED_GRAPH}> {{ "
                              f"?s <{ns.OF_OBJECT}> <{object_iri(object_id)}> ; ?p ?o }} }}")
        triples = ((r["s"], r["p"], r["o"]) for r in rows)
    for s, p, o in triples:
        if p == ns.RDF_TYPE:
            if o == ns.OBSERVATION:
                typed.add(s)
            continue
        props.setdefault(s, []).append((p, o))
    out = []
    decode = facts.encoder.decode_parts
    for node in typed:
        ids, obj, instance_id, time, source = decode(node, props.get(node, []))
        out.append(Record(node, ids, obj or node, instance_id, time or "", source))
    out.sort(key=lambda r: (time_key(r.time), natural_key(r.instance_id), r.node))
    return out


def observations(facts: "Facts", object_id: object = None, latest: bool = False) -> list[Observation]:
    """Stored observations, oldest first; ``latest``: each object's most recent one only."""
    found = records(facts, object_id)
    if latest:
        last: dict[str, Record] = {}
        for r in found:
            last[r.object_id] = r
        found = sorted(last.values(), key=lambda r: (time_key(r.time), natural_key(r.instance_id), r.node))
    schema = facts.schema
    return [Observation(tuple(schema.value_name(g) for g in r.ids), r.object_id, r.instance_id,
                        r.time or None,
                        r.source, r.node) for r in found]


def records_dataset(facts: "Facts") -> Dataset:
    """The observed facts as a training :class:`Dataset` through :func:`records` (any store), named after
    the KB or its one source. The KB reads with :func:`linkkb.facts.dataset.read_dataset`, which streams
    where the store can and otherwise calls this."""
    found = records(facts)
    rows = [np.asarray(r.ids, dtype=np.int64) for r in found]
    sources = {r.source for r in found}
    name = facts.name or (next(iter(sources)) or "" if len(sources) == 1 else "")
    return Dataset(facts.schema, rows, np.array([r.object_id for r in found], dtype=object),
                   np.array([r.instance_id if r.instance_id is not None else r.node for r in found],
                            dtype=object), name)


def count_observations(facts: "Facts") -> int:
    """How many observations the KB holds (one SPARQL count)."""
    rows = facts.store.query(f"SELECT (COUNT(?s) AS ?n) WHERE {{ GRAPH <{ns.OBSERVED_GRAPH}> "
                          f"{{ ?s a lk:Observation }} }}")
    return int(rows[0]["n"])


def stats(facts: "Facts") -> KBStats:
    """Counts of observations, objects, triples, predictions, and per role: those an on-disk store
    keeps when they hold (:mod:`linkkb.facts.counts`), else counted now (and kept)."""
    from linkkb.facts import counts

    kept = counts.load(facts.store)
    if kept is not None:
        return _kept_stats(facts, kept)
    token = facts.store.write_token()
    result = _counted(facts)
    counts.save(facts.store, counts.as_counts(result), token)
    return result


def _kept_stats(facts: "Facts", kept: dict) -> KBStats:
    g = f"<{ns.OBSERVED_GRAPH}>"
    used = {str(r["p"]) for r in facts.store.query(f"SELECT ?p WHERE {{ VALUES ?p {{ "
                                                    + " ".join(f"<{ns.role_iri(r.name)}>" for r in facts.schema.roles)
                                                    + f" }} FILTER EXISTS {{ GRAPH {g} {{ ?s ?p ?v }} }} }}")}
    values = {r.name: _values_used(facts, r) if ns.role_iri(r.name) in used else 0 for r in facts.schema.roles}
    roles = [RoleStats(r.name, int(kept["roles"].get(r.name, 0)), values[r.name], len(r.values))
             for r in facts.schema.roles]
    return KBStats(kept["observations"], kept["objects"], kept["triples"], kept["observed_triples"],
                   kept["predicted_triples"], kept["predictions"], facts.store.kind, facts.schema.name, roles)


def _values_used(facts: "Facts", role) -> int:
    """How many values of ``role`` some observation has (one index lookup per value of the schema)."""
    iris = " ".join(f"<{iri}>" for iri in facts.encoder.value_iris[facts.schema.role_slice(role.name)])
    rows = facts.store.query(f"SELECT (COUNT(?v) AS ?n) WHERE {{ VALUES ?v {{ {iris} }} FILTER EXISTS {{ GRAPH "
                             f"<{ns.OBSERVED_GRAPH}> {{ ?s <{ns.role_iri(role.name)}> ?v }} }} }}")
    return int(rows[0]["n"])


def _counted(facts: "Facts") -> KBStats:
    store, g = facts.store, f"<{ns.OBSERVED_GRAPH}>"
    head = store.query(f"""SELECT (COUNT(DISTINCT ?s) AS ?n) (COUNT(DISTINCT ?obj) AS ?objects)
        WHERE {{ GRAPH {g} {{ ?s a lk:Observation ; lk:ofObject ?obj }} }}""")[0]
    per_role = store.query(f"""SELECT ?p (COUNT(DISTINCT ?s) AS ?n) (COUNT(DISTINCT ?v) AS ?nv)
        WHERE {{ GRAPH {g} {{ ?s a lk:Observation ; ?p ?v }} }} GROUP BY ?p""")
    npred = store.query(f"SELECT (COUNT(?p) AS ?n) WHERE {{ GRAPH <{ns.PREDICTED_GRAPH}> "
                        f"{{ ?p a lk:Prediction }} }}")[0]["n"]
    used = {str(r["p"]): (int(r["n"]), int(r["nv"])) for r in per_role}
    roles = [RoleStats(r.name, *used.get(ns.role_iri(r.name), (0, 0)), len(r.values)) for r in facts.schema.roles]
    return KBStats(int(head["n"] or 0), int(head["objects"] or 0), store.count(),
                   store.count(ns.OBSERVED_GRAPH), store.count(ns.PREDICTED_GRAPH), int(npred or 0),
                   store.kind, facts.schema.name, roles)


def export(facts: "Facts", path: Path, format: str | None = None, predictions: bool = True) -> Path:
    """Write the KB to a file (see :meth:`KnowledgeBase.export`); returns the path."""
    fmt = export_format(path, format)
    if fmt == "jsonl":
        export_jsonl(observations(facts), path)
        return path
    graphs = [ns.OBSERVED_GRAPH] + ([ns.PREDICTED_GRAPH] if predictions else [])
    facts.store.dump(path, fmt, graphs)
    return path
