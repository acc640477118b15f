"""Streaming import and streaming read-back, for KBs of millions of observations.

``import_observations(kb, iterable)`` writes observations as they come: each is validated, encoded
and turned into N-Quads while the store reads them, in ONE store transaction (Oxigraph ``load`` from
a lazy reader; the remote store stages and moves; rdflib undoes), so memory stays flat however many
there are and a bad row anywhere (an unknown value, a duplicate IRI, Ctrl-C) leaves the KB as it
was. ``iter_jsonl(path)`` reads a JSON Lines file one observation at a time to feed it.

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

import json
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from linkkb.ontology import Dataset, DataFormatError, Observation
from linkkb.ontology import namespaces as ns

from .rdf_io import Run, check_iri, new_iri, now, observation_placement, run_iri
from .reading import natural_key

CHECK_EVERY = 5000


def iter_jsonl(path: str | Path) -> Iterator[Observation]:
    """Observations of a JSON Lines file (``{"object_id", "instance_id", "properties": [[role, value]]}``
    per line), one at a time."""
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                d = json.loads(line)
                yield Observation.make([tuple(p) for p in d["properties"]], d.get("object_id"), d.get("instance_id"),
                                       d.get("time"), d.get("source"), d.get("iri"))
            except (ValueError, KeyError, TypeError) as e:
                raise DataFormatError(f"{path}:{n}: not an observation line ({type(e).__name__}: {e})") from None


def import_observations(kb, observations: Iterable[Observation], source: str | None = None,
                        progress: bool = False, total: int | None = None, prefetch: bool = True) -> int:
    """Stream observations into the KB in one transaction; returns how many were added.

    ``prefetch`` (Oxigraph only): read, validate and encode the observations in a helper thread
    (``prefetched``), so that Python's share overlaps the store's parsing and inserting, which runs
    without the GIL. (rdflib's store is not thread-safe, and a remote store waits on the network.)"""
    count = [0]
    text = nquads(kb, observations, source, progress, total, count)
    if prefetch and kb.store.kind == "oxigraph":
        text = prefetched(text)
    kb.check_writable()
    kb.mark_data_changed()          # a new data version BEFORE the facts change (a stored model may look stale, never fresh)
    try:
        kb.store.add_nquads(text)
    finally:
        getattr(text, "close", lambda: None)()   # a failed or cancelled load stops the helper thread now
    kb.writes += 1
    return count[0]


def nquads(kb, observations: Iterable[Observation], source: str | None = None, progress: bool = False,
           total: int | None = None, count: list | None = None) -> Iterator[str]:
    """The N-Quads text of observations as the KB would store them (validated; fresh node IRIs),
    one block per observation, then the run nodes. ``count[0]`` counts the observations read."""
    stamp = now()
    batch_run = Run(run_iri(source) if source else new_iri(ns.RUN_PREFIX + "import-"), label=source or "import")
    runs: dict[str, Run] = {}
    encode = kb.encoder.observation
    count = [0] if count is None else count
    used_batch = [False]
    it = iter(observations)
    if progress:
        import sys

        from tqdm import tqdm

        it = iter(tqdm(it, total=total, desc="import", unit="obs", file=sys.stderr, leave=False, mininterval=1))

    def text() -> Iterator[str]:
        given: list[str] = []
        seen: set[str] = set()
        for o in it:
            count[0] += 1
            where = f"observation {count[0]}" + (f" (object {o.object_id})" if o.object_id is not None else "")
            ids = kb.encode(o, where)
            if o.iri:
                check_iri(o.iri)
                if o.iri in seen:
                    raise DataFormatError(f"{where}: the observation IRI <{o.iri}> appears twice in one import")
                seen.add(o.iri)
                given.append(o.iri)
                if len(given) >= CHECK_EVERY:
                    kb.check_new(given)           # queries see the store as it was before this import
                    given = []
            node, obj, run, at = observation_placement(o, runs, batch_run, stamp)
            used_batch[0] = used_batch[0] or run is batch_run
            yield encode(node, ids, obj, o.instance_id, at, run.iri)
        if given:
            kb.check_new(given)
        if count[0]:
            for run in ([batch_run] if used_batch[0] else []) + list(runs.values()):
                yield from run.lines(ns.OBSERVED_GRAPH)

    return text()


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
    order = sorted(range(len(nodes)), key=lambda i: (times[i], natural_key(instances[i]), nodes[i]))
    return Dataset(kb.schema, [rows[i] for i in order], np.array([objects[i] for i in order], dtype=object),
                   np.array([instances[i] if instances[i] is not None else nodes[i] for i in order], dtype=object),
                   kb.name)
