"""The observations object memory works from, as arrays: read from the store in one pass, kept in
the KB folder with the data version, and extended in place by new observations.

Why: object memory needs every observation's object, time and value ids, and nothing else. Reading
them as Python observation objects costs about a millisecond each, in every new process. The pass
is the grouped walk that reads training data (:func:`linkkb.facts.dataset.observation_runs`) where
the store streams quads grouped by subject, else one grouped SPARQL ``SELECT`` (one row per
observation, its value IRIs joined in one string) that lets the store's engine do the walk. The arrays are then written to ``DIR/memory/observations.safetensors``
with the ``data_version`` they match (in the file's metadata), so the next process reads them in
milliseconds; ``kb.observe`` and ``kb.import_file`` append what they wrote instead of having them
read again. (Object memory, :mod:`linkkb.memory`, is the reader; the arrays are facts, so imports,
a layer below it, can keep them.)

``Observed`` holds, per observation ``i``: ``obj[i]`` (index into ``object_ids``), ``times[i]``
(seconds since the epoch, NaN for an untimed observation or an unreadable time) and its global value
ids ``ids[indptr[i]:indptr[i + 1]]``.
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Iterator, Sequence, TYPE_CHECKING

import numpy as np

from linkkb.ontology import Observation
from linkkb.ontology import namespaces as ns
from linkkb.ontology.histories import History, encode_many, readable_time

if TYPE_CHECKING:
    from linkkb.facts.core import Facts

STATE_DIR = "memory"
ARRAYS_FILE = "observations.safetensors"
FORMAT = 1


@dataclass
class Observed:
    """Every observation of a KB as arrays (see the module docstring)."""

    object_ids: list[str]
    obj: np.ndarray
    times: np.ndarray
    indptr: np.ndarray
    ids: np.ndarray
    index: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.index:
            self.index = {o: i for i, o in enumerate(self.object_ids)}

    def __len__(self) -> int:
        return len(self.obj)

    def appended(self, rows: Sequence[tuple[str, float, Sequence[int]]]) -> "Observed":
        """These arrays with more observations ``(object id, time, value ids)`` after them."""
        ids, index = list(self.object_ids), dict(self.index)
        obj = []
        for o, _, _ in rows:
            if o not in index:
                index[o] = len(ids)
                ids.append(o)
            obj.append(index[o])
        lengths = np.array([len(v) for _, _, v in rows], dtype=np.int64)
        flat = np.array([g for _, _, v in rows for g in v], dtype=np.int64)
        return Observed(ids, np.concatenate([self.obj, np.array(obj, dtype=np.int64)]),
                        np.concatenate([self.times, np.array([t for _, t, _ in rows], dtype=np.float64)]),
                        np.concatenate([self.indptr, self.indptr[-1] + np.cumsum(lengths)]),
                        np.concatenate([self.ids, flat]), index)

    def select(self, objects: Sequence[str]) -> "Observed":
        """The observations of these objects only."""
        keep = np.array([self.index[o] for o in objects if o in self.index], dtype=np.int64)
        rows = np.flatnonzero(np.isin(self.obj, keep))
        remap = np.full(len(self.object_ids), -1, dtype=np.int64)
        remap[keep] = np.arange(len(keep))
        lengths = np.diff(self.indptr)[rows]
        flat = np.concatenate([self.ids[self.indptr[i]:self.indptr[i + 1]] for i in rows]) if len(rows) \
            else np.zeros(0, np.int64)
        return Observed([self.object_ids[k] for k in keep], remap[self.obj[rows]], self.times[rows],
                        np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64), flat.astype(np.int64))

    def histories(self, schema: Any) -> dict[str, History]:
        """One :class:`History` per object (in first-seen order)."""
        return encode_many(schema, self.object_ids, self.obj, self.times, self.indptr, self.ids)

    @cached_property
    def by_object(self) -> tuple[np.ndarray, np.ndarray]:
        """(observation indices sorted by object, stable; bounds): object ``k``'s observations are
        ``order[bounds[k]:bounds[k + 1]]`` in the order they were recorded."""
        small = self.obj.astype(np.uint16) if len(self.object_ids) <= 1 << 16 else self.obj   # a radix sort
        order = np.argsort(small, kind="stable")
        return order, np.searchsorted(self.obj[order], np.arange(len(self.object_ids) + 1))

    def history(self, schema: Any, k: int) -> History:
        """The history of object ``object_ids[k]`` alone (what :meth:`histories` gives it)."""
        order, bounds = self.by_object
        rows = order[bounds[k]:bounds[k + 1]]
        lengths = np.diff(self.indptr)[rows]
        take = np.concatenate([np.arange(self.indptr[i], self.indptr[i + 1]) for i in rows])
        oid = self.object_ids[k]
        return encode_many(schema, [oid], np.zeros(len(rows), np.int64), self.times[rows],
                           np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64), self.ids[take])[oid]

    def tail(self, start: int) -> "Observed":
        """Observations ``start:`` alone (the same object ids and index)."""
        base = self.indptr[start]
        return Observed(self.object_ids, self.obj[start:], self.times[start:], self.indptr[start:] - base,
                        self.ids[base:], self.index)


class HistoryMap(Mapping):
    """The histories of every object in ``observed`` by id, each encoded when first asked for; all
    of them at once on whole arrays (:func:`encode_many`) when all are asked for."""

    def __init__(self, schema: Any, observed: Observed) -> None:
        self.schema, self.observed = schema, observed
        self.done: dict[str, History] = {}
        self.complete = False

    def __len__(self) -> int:
        return len(self.observed.object_ids)

    def __iter__(self) -> Iterator[str]:
        return iter(self.observed.object_ids)

    def __contains__(self, oid: object) -> bool:
        return oid in self.observed.index

    def __getitem__(self, oid: str) -> History:
        h = self.done.get(oid)
        if h is None:
            h = self.done[oid] = self.observed.history(self.schema, self.observed.index[oid])
        return h

    def all(self) -> dict[str, History]:
        """Every history (encoded together the first time)."""
        if not self.complete:
            self.done, self.complete = {**self.observed.histories(self.schema), **self.done}, True
        return self.done

    def values(self):  # type: ignore[override]
        return self.all().values()

    def items(self):  # type: ignore[override]
        return self.all().items()


def empty() -> Observed:
    return Observed([], np.zeros(0, np.int64), np.zeros(0), np.zeros(1, np.int64), np.zeros(0, np.int64))


def rows_of(facts: Any, observations: Sequence[Observation], nodes: Sequence[str]) -> list[tuple[str, float, list[int]]]:
    """``(object id, time, value ids)`` of observations just written (their node IRIs ``nodes``)."""
    out = []
    for o, node in zip(observations, nodes):
        oid = o.object_id if o.object_id is not None else node.rsplit(":", 1)[-1]
        out.append((str(oid), readable_time(o.time), sorted({facts.value_id(r, v) for r, v in o.pairs})))
    return out


def scan(facts: Any) -> Observed:
    """Every observation of the KB's store: walked in the store's own subject order where it streams
    grouped quads (the walk that reads training data, about twice as fast), else in one grouped
    SPARQL scan (see the module docstring)."""
    iri_to_id = facts.encoder.iri_to_id
    index: dict[str, int] = {}
    names: list[str] = []
    obj, times, lengths, flat = [], [], [], []
    for o, when, values in (walked_rows if facts.store.capabilities.grouped_quads else selected_rows)(facts):
        k = index.get(o)
        if k is None:
            k = index[o] = len(names)
            names.append(o)
        vals = [iri_to_id[v] for v in values if v in iri_to_id]
        obj.append(k)
        times.append(readable_time(when))
        lengths.append(len(vals))
        flat.extend(vals)
    indptr = np.concatenate([[0], np.cumsum(np.array(lengths, dtype=np.int64))]).astype(np.int64)
    return Observed(names, np.array(obj, dtype=np.int64), np.array(times, dtype=np.float64), indptr,
                    np.array(flat, dtype=np.int64), index)


def walked_rows(facts: Any) -> Iterator[tuple[str, "str | None", list[str]]]:
    """(object id, stored time, value IRIs) per observation, from the grouped walk."""
    from linkkb.facts.dataset import observation_runs

    for run in observation_runs(facts):
        if run.obj is not None:                # as the SPARQL scan: an observation needs its object
            yield _unquote(run.obj), run.when, [v for _, v in run.values]


def selected_rows(facts: Any) -> Iterator[tuple[str, "str | None", list[str]]]:
    """(object id, stored time, value IRIs) per observation, from one grouped SPARQL SELECT."""
    g, val = ns.OBSERVED_GRAPH, ns.VAL
    rows = facts.store.query(
        f"SELECT ?obj ?t (GROUP_CONCAT(STR(?v); separator=' ') AS ?vs) WHERE {{ GRAPH <{g}> {{ "
        f"?s a <{ns.OBSERVATION}> ; <{ns.OF_OBJECT}> ?obj ; ?p ?v FILTER(STRSTARTS(STR(?v), '{val}')) "
        f"OPTIONAL {{ ?s <{ns.PROV_GENERATED_AT}> ?t }} }} }} GROUP BY ?s ?obj ?t")
    prefix = len(ns.OBJECT_PREFIX)
    for r in rows:
        o = str(r["obj"])
        yield (_unquote(o[prefix:]) if o.startswith(ns.OBJECT_PREFIX) else o,
               None if r.get("t") is None else str(r["t"]), str(r["vs"]).split(" "))


def _unquote(text: str) -> str:
    from urllib.parse import unquote

    return unquote(text)


def fold_into_folder(facts: "Facts", before: str, rows: Sequence[tuple[str, "str | None", Sequence[int]]]) -> None:
    """An import wrote ``rows`` ``(object id, stored time, value ids)`` on data version ``before``
    (``""``: into an empty KB): extend the stored arrays of that version to the new one. Nothing
    is written when the folder holds no arrays of ``before`` (the next reader scans the store)."""
    base = empty() if before == "" else load(facts.path, before)
    if base is None or not rows:
        return
    try:
        save(facts.path, facts.data_version, base.appended([(o, readable_time(t), v) for o, t, v in rows]))
    except OSError:
        pass


# ---- kept in the KB folder ---------------------------------------------------------------------------
def read_arrays(path: Path, want: dict[str, str]) -> tuple[dict[str, np.ndarray], dict[str, str]] | None:
    """(arrays, metadata) of a safetensors file whose metadata holds every ``want`` item; None when
    it is absent, holds other items, or cannot be read. Object memory keeps its state this way."""
    from safetensors import SafetensorError, safe_open

    if not path.exists():
        return None
    try:
        with safe_open(str(path), framework="numpy") as f:
            meta = f.metadata() or {}
            if any(meta.get(k) != v for k, v in want.items()):
                return None
            return {k: f.get_tensor(k) for k in f.keys()}, meta
    except (OSError, ValueError, SafetensorError):
        return None


def write_arrays(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, str]) -> None:
    """Write ``arrays`` with ``meta`` in one file (to a temp name, then renamed: a reader sees the
    old file or the new one)."""
    from safetensors.numpy import save_file

    path.parent.mkdir(exist_ok=True)
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}"
    try:
        save_file({k: np.ascontiguousarray(v) for k, v in arrays.items()}, str(tmp), metadata=meta)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def load(folder: Path, data_version: str) -> Observed | None:
    """The stored arrays if they match ``data_version``; None when absent, stale or unreadable."""
    if not data_version:
        return None
    got = read_arrays(Path(folder) / STATE_DIR / ARRAYS_FILE, {"format": str(FORMAT), "data_version": data_version})
    if got is None:
        return None
    t, meta = got
    try:
        return Observed(list(json.loads(meta["object_ids"])), t["obj"], t["times"], t["indptr"], t["ids"])
    except (KeyError, TypeError, json.JSONDecodeError):
        return None


def save(folder: Path, data_version: str, observed: Observed) -> None:
    """Write the arrays with their data version and object ids in one file (atomically)."""
    meta = {"format": str(FORMAT), "data_version": data_version, "object_ids": json.dumps(observed.object_ids)}
    write_arrays(Path(folder) / STATE_DIR / ARRAYS_FILE,
                 {"obj": observed.obj, "times": observed.times, "indptr": observed.indptr, "ids": observed.ids}, meta)
