"""Streaming helpers for KBs of millions of observations: the N-Quads helper thread of the import
(:func:`prefetched`, used by :mod:`linkkb.ingest`) and the streaming read-back (:func:`read_dataset`).

``read_dataset(kb)`` is the training :class:`Dataset` read back from the store without first
collecting every triple: on Oxigraph it walks the observed graph's quads in the store's own index
order, in which all triples of one subject are adjacent, and turns each subject into one encoded row
as soon as its run ends. Other stores fall back to :meth:`KnowledgeBase.dataset`.

Why read from the store rather than keep an encoded table beside it: the store stays the one source
of truth. SPARQL updates, retractions and other programs writing the same (possibly remote) store
change what the next training run sees, with nothing to keep in step; the price is one pass over the
triples (measured in ``benchmarks/scale.py``).
"""

from __future__ import annotations

from typing import Iterable, Iterator

import numpy as np

from linkkb.ontology import Dataset, DataFormatError
from linkkb.ontology import namespaces as ns

from .rdf_io import time_key
from .reading import natural_key

_DONE = object()


def prefetched(pieces: Iterable[str], chunk: int = 1000, depth: int = 8) -> Iterator[str]:
    """``pieces``, made by a helper thread up to ``depth`` chunks of ``chunk`` pieces ahead.

    The store (Oxigraph's ``load``) parses and inserts with the GIL released, and calls back into
    Python only to read; so the N-Quads of the next observations are made while the store works on
    the last ones. An exception in the helper (a bad row) is raised here, in the reader, where it
    aborts the store's transaction as before; when the reader stops early (the store failed, Ctrl-C)
    the helper stops too. Order and content are exactly those of ``pieces``."""
    import itertools
    import queue
    import threading

    q: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(item: object) -> None:
        while not stop.is_set():
            try:
                q.put(item, timeout=0.1)
                return
            except queue.Full:
                pass

    def produce() -> None:
        try:
            it = iter(pieces)
            while not stop.is_set():
                block = list(itertools.islice(it, chunk))
                if not block:
                    break
                put(block)
            put(_DONE)
        except BaseException as e:      # handed to the reader, raised there
            put(e)

    helper = threading.Thread(target=produce, name="linkkb-import-nquads", daemon=True)
    helper.start()
    try:
        while True:
            item = q.get()
            if item is _DONE:
                return
            if isinstance(item, BaseException):
                raise item
            yield from item
    finally:
        stop.set()
        helper.join()


def read_dataset(kb) -> Dataset:
    """The KB's observed facts as a training Dataset, streamed from the store (see the module doc).
    Same rows, ids and order as :meth:`KnowledgeBase.dataset`."""
    from .store import OxigraphStore

    store = kb.store
    if not isinstance(store, OxigraphStore):
        return kb.dataset()
    quads = store.quads(ns.OBSERVED_GRAPH)
    iri_to_id = kb.encoder.iri_to_id
    roles = set(kb.encoder.iri_to_role)
    of_object, instance, at, rdf_type = ns.OF_OBJECT, ns.INSTANCE_ID, ns.PROV_GENERATED_AT, ns.RDF_TYPE
    obj_prefix = len(ns.OBJECT_PREFIX)
    nodes: list[str] = []
    rows: list[np.ndarray] = []
    objects: list[str] = []
    instances: list[str | None] = []
    times: list[str] = []
    done: set[str] = set()

    last = None
    ids: list[int] = []
    obj = iid = when = None
    typed = False

    def flush() -> None:
        if last is None or not typed:
            return
        if last in done:
            raise DataFormatError("the store did not return an observation's triples together; "
                                  "use KnowledgeBase.dataset() for this store")
        done.add(last)
        nodes.append(last)
        rows.append(np.unique(np.asarray(ids, dtype=np.int64)))
        objects.append(obj if obj is not None else last)
        instances.append(iid)
        times.append(when or "")

    for q in quads:
        s = q.subject.value
        if s != last:
            flush()
            last, ids, obj, iid, when, typed = s, [], None, None, None, False
        p = q.predicate.value
        if p in roles:
            gid = iri_to_id.get(q.object.value)
            if gid is None:
                raise DataFormatError(f"observation <{s}> has {q.object} for {p}: not a value of the KB's schema")
            ids.append(gid)
        elif p == of_object:
            v = q.object.value
            obj = v[obj_prefix:] if v.startswith(ns.OBJECT_PREFIX) else v
        elif p == instance:
            iid = q.object.value
        elif p == at:
            when = q.object.value
        elif p == rdf_type and q.object.value == ns.OBSERVATION:
            typed = True
    flush()
    order = sorted(range(len(nodes)), key=lambda i: (time_key(times[i]), natural_key(instances[i]), nodes[i]))
    return Dataset(kb.schema, [rows[i] for i in order], np.array([objects[i] for i in order], dtype=object),
                   np.array([instances[i] if instances[i] is not None else nodes[i] for i in order], dtype=object),
                   kb.name)
