"""The one reader from the KB to a training :class:`Dataset`.

``read_dataset(kb)`` reads the training Dataset back from the store without first collecting every
triple: on a store that can stream one graph's quads grouped by subject (the in-process Oxigraph
store: ``store.capabilities.grouped_quads``) it walks the observed graph in the store's own index
order, in which all triples of one subject are adjacent, and turns each subject into one encoded row
as soon as its run ends. Other stores (rdflib in memory, a remote SPARQL store) go through
:func:`linkkb.facts.reading.records`. Both give the same rows, ids and order.

Why read from the store rather than keep an encoded table beside it: the store stays the one source
of truth. SPARQL updates, retractions and other programs writing the same (possibly remote) store
change what the next training run sees, with nothing to keep in step; the price is one pass over the
triples (measured in ``benchmarks/scale.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterator

import numpy as np

from linkkb.ontology import Dataset, DataFormatError
from linkkb.ontology import namespaces as ns

from linkkb.facts.rdf import time_key
from linkkb.facts.reading import natural_key, records_dataset

if TYPE_CHECKING:
    from linkkb.facts.core import Facts


@dataclass
class Run:
    """One observation node as the grouped walk met it: its (role predicate, value IRI) pairs and what
    it says of its object, instance, time and source (None where it says nothing)."""

    node: str
    values: list[tuple[str, str]]
    obj: str | None
    instance: str | None
    when: str | None
    source: str | None


def observation_runs(facts: "Facts") -> Iterator[Run]:
    """Every observation of the observed graph, one :class:`Run` each, from a store that streams a
    graph's quads grouped by subject (``store.capabilities.grouped_quads``); a subject met twice is a
    ``DataFormatError`` (the store broke the grouping this relies on)."""
    roles = set(facts.encoder.iri_to_role)
    of_object, instance, at, rdf_type = ns.OF_OBJECT, ns.INSTANCE_ID, ns.PROV_GENERATED_AT, ns.RDF_TYPE
    obj_prefix, run_prefix, generated_by = len(ns.OBJECT_PREFIX), len(ns.RUN_PREFIX), ns.PROV_GENERATED_BY
    done: set[str] = set()

    def finished(run: Run) -> Run:
        if run.node in done:
            raise DataFormatError("the store did not return an observation's triples together; "
                                  "use KnowledgeBase.dataset() for this store")
        done.add(run.node)
        return run

    run: Run | None = None
    typed = False
    for q in facts.store.quads(ns.OBSERVED_GRAPH):
        s = q.subject.value
        if run is None or s != run.node:
            if run is not None and typed:
                yield finished(run)
            run, typed = Run(s, [], None, None, None, None), False
        p = q.predicate.value
        if p in roles:
            run.values.append((p, q.object.value))
        elif p == of_object:
            v = q.object.value
            run.obj = v[obj_prefix:] if v.startswith(ns.OBJECT_PREFIX) else v
        elif p == instance:
            run.instance = q.object.value
        elif p == at:
            run.when = q.object.value
        elif p == generated_by:
            v = q.object.value
            run.source = v[run_prefix:] if v.startswith(ns.RUN_PREFIX) else v
        elif p == rdf_type and q.object.value == ns.OBSERVATION:
            typed = True
    if run is not None and typed:
        yield finished(run)


def read_dataset(facts: "Facts") -> Dataset:
    """The KB's observed facts as a training Dataset, streamed from the store where it can be (see the
    module doc); the same rows, ids, order and name as :func:`linkkb.facts.reading.records_dataset`."""
    if not facts.store.capabilities.grouped_quads:
        return records_dataset(facts)
    iri_to_id = facts.encoder.iri_to_id
    nodes: list[str] = []
    rows: list[np.ndarray] = []
    objects: list[str] = []
    instances: list[str | None] = []
    times: list[str] = []
    sources: set[str | None] = set()
    for run in observation_runs(facts):
        ids = []
        for p, v in run.values:
            gid = iri_to_id.get(v)
            if gid is None:
                raise DataFormatError(f"observation <{run.node}> has <{v}> for {p}: not a value of the KB's schema")
            ids.append(gid)
        nodes.append(run.node)
        rows.append(np.unique(np.asarray(ids, dtype=np.int64)))
        objects.append(run.obj if run.obj is not None else run.node)
        instances.append(run.instance)
        times.append(run.when or "")
        sources.add(run.source)
    order = sorted(range(len(nodes)), key=lambda i: (time_key(times[i]), natural_key(instances[i]), nodes[i]))
    return Dataset(facts.schema, [rows[i] for i in order], np.array([objects[i] for i in order], dtype=object),
                   np.array([instances[i] if instances[i] is not None else nodes[i] for i in order], dtype=object),
                   facts.name or (next(iter(sources)) or "" if len(sources) == 1 else ""))
