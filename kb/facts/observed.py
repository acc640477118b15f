"""The observations object memory works from, as arrays: read from the store in one SPARQL scan,
kept in the KB folder with the data version, and extended in place by new observations.

Why: object memory needs every observation's object, time and value ids, and nothing else. Reading
them as Python observation objects costs about a millisecond each, in every new process; one
grouped SPARQL ``SELECT`` (one row per observation, its value IRIs joined in one string) lets the
store's engine do the walk. The arrays are then written to ``DIR/memory/observations.safetensors``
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence, TYPE_CHECKING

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
    """Every observation of the KB's store, in one grouped SPARQL scan (see the module docstring)."""
    g, val = ns.OBSERVED_GRAPH, ns.VAL
    rows = facts.store.query(
        f"SELECT ?obj ?t (GROUP_CONCAT(STR(?v); separator=' ') AS ?vs) WHERE {{ GRAPH <{g}> {{ "
        f"?s a <{ns.OBSERVATION}> ; <{ns.OF_OBJECT}> ?obj ; ?p ?v FILTER(STRSTARTS(STR(?v), '{val}')) "
        f"OPTIONAL {{ ?s <{ns.PROV_GENERATED_AT}> ?t }} }} }} GROUP BY ?s ?obj ?t")
    iri_to_id = facts.encoder.iri_to_id
    prefix = len(ns.OBJECT_PREFIX)
    index: dict[str, int] = {}
    names: list[str] = []
    obj, times, lengths, flat = [], [], [], []
    for r in rows:
        o = str(r["obj"])
        o = _unquote(o[prefix:]) if o.startswith(ns.OBJECT_PREFIX) else o
        k = index.get(o)
        if k is None:
            k = index[o] = len(names)
            names.append(o)
        vals = [iri_to_id[v] for v in str(r["vs"]).split(" ") if v in iri_to_id]
        obj.append(k)
        times.append(readable_time(None if r.get("t") is None else str(r["t"])))
        lengths.append(len(vals))
        flat.extend(vals)
    indptr = np.concatenate([[0], np.cumsum(np.array(lengths, dtype=np.int64))]).astype(np.int64)
    return Observed(names, np.array(obj, dtype=np.int64), np.array(times, dtype=np.float64), indptr,
                    np.array(flat, dtype=np.int64), index)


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
def load(folder: Path, data_version: str) -> Observed | None:
    """The stored arrays if they match ``data_version``; None when absent, stale or unreadable."""
    from safetensors import safe_open

    path = Path(folder) / STATE_DIR / ARRAYS_FILE
    if not data_version or not path.exists():
        return None
    try:
        with safe_open(str(path), framework="numpy") as f:
            meta = f.metadata() or {}
            if meta.get("format") != str(FORMAT) or meta.get("data_version") != data_version:
                return None
            t = {k: f.get_tensor(k) for k in ("obj", "times", "indptr", "ids")}
        return Observed(list(json.loads(meta["object_ids"])), t["obj"], t["times"], t["indptr"], t["ids"])
    except (OSError, ValueError, KeyError, TypeError, json.JSONDecodeError):
        return None


def save(folder: Path, data_version: str, observed: Observed) -> None:
    """Write the arrays with their data version and object ids in one file (to a temp name, then
    renamed: a reader sees the old file or the new one)."""
    from safetensors.numpy import save_file

    base = Path(folder) / STATE_DIR
    base.mkdir(exist_ok=True)
    tmp = base / f".{ARRAYS_FILE}.{uuid.uuid4().hex}"
    meta = {"format": str(FORMAT), "data_version": data_version, "object_ids": json.dumps(observed.object_ids)}
    try:
        save_file({"obj": observed.obj, "times": observed.times, "indptr": observed.indptr, "ids": observed.ids},
                  str(tmp), metadata=meta)
        os.replace(tmp, base / ARRAYS_FILE)
    finally:
        tmp.unlink(missing_ok=True)
