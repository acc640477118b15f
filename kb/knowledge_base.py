"""The knowledge base: observed facts as RDF n-ary nodes, reasoners that learn from them, answers as
ranked distributions, and predictions written back as uncertain facts with provenance.

>>> kb = KnowledgeBase("link")
>>> kb.observe({"class": "cup", "material": "glass", "location": "in sink"}, object_id=17)
>>> kb.ask({"class": "cup", "material": "glass"}, target="location", reasoner="prior").top(3)

The KB talks to reasoners only through the registry and the :class:`Reasoner` interface (``fit``,
``predict``, ``save``/``load_model``); it never reaches into their internals. It loads stored models with
``answer_only=True``: the reasoner package then decides whether it can answer without torch.
"""

from __future__ import annotations

import hashlib
import json
import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence, Union

import numpy as np

from linkkb.ontology import (Dataset, DataFormatError, Distribution, Observation, Query,
                             QueryBatch, QueryError, ReasonerError, Schema, SchemaError, UnknownRoleError,
                             UnknownValueError, load_schema, write_text)
from linkkb.ontology import namespaces as ns

from . import folder as kbfolder
from .staging import recover

from .rdf_io import Encoder, Run, check_iri, export_format, export_jsonl, new_iri, now, object_iri, run_iri
from .store import SelectResult, Store, StoreError
from .stores import open_store

DEFAULT_REASONER = "link-ar"
META_FILE = "kb.json"
STORE_DIR = "oxigraph"

ObservationLike = Union[Observation, Mapping[str, Any]]
QueryLike = Union[Query, Mapping[str, Any], tuple]


class StaleModelWarning(UserWarning):
    """A stored model was trained on other data than the KB now holds."""


class ImportResult(int):
    """How many observations an import added (an ``int``), and how many it skipped because the KB
    already held them (``.skipped``)."""

    skipped: int = 0

    def __new__(cls, added: int, skipped: int = 0) -> "ImportResult":
        obj = super().__new__(cls, added)
        obj.skipped = skipped
        return obj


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
class _Record:
    node: str
    ids: list[int]
    object_id: str
    instance_id: str | None
    time: str
    source: str | None


def _natural(text: str | None) -> tuple:
    if text is None:
        return (0, 0, "")
    return (1, int(text), "") if text.isdigit() else (2, 0, text)


class KnowledgeBase:
    """Observations, predictions and reasoners over one schema and one RDF store.

    ``schema``: ``"link"`` (default for a new KB), a Schema, or a schema file. ``store``: ``"oxigraph"``
    (default), ``"memory"`` (rdflib), ``"sparql"`` (a remote SPARQL 1.1 store at ``endpoint``; see
    :mod:`linkkb.sparql_store`) or a :class:`Store` object. ``path``: a folder for an on-disk KB
    (Oxigraph, or kb.json and models beside a remote store); reopening it restores its schema and facts.
    """

    def __init__(self, schema: "str | Path | Schema | None" = None, store: "str | Store | None" = None,
                 path: str | Path | None = None, name: str = "", endpoint: str | None = None,
                 read_only: bool = False, lock_timeout: float = kbfolder.DEFAULT_LOCK_TIMEOUT,
                 report=None) -> None:
        """``read_only=True`` opens an existing on-disk KB for reading: any number of readers share
        it. A writer (the default) holds the folder alone; while others use it, it tells ``report``
        (a callable taking a string) once and waits up to ``lock_timeout`` seconds."""
        self.path = Path(path) if path is not None else None
        self.read_only = bool(read_only and self.path is not None)
        self._lock: kbfolder.FolderLock | None = None
        self._models: dict[str, Any] = {}
        self._model_hash: dict[str, str] = {}
        self._trained_on: dict[str, dict] = {}
        self.data_version = ""
        self.writes = 0                 # committed observation writes through this object
        if self.path is not None:
            if self.path.exists() and not self.path.is_dir():
                raise DataFormatError(f"{self.path} is a file, not a KB folder")
            if self.read_only and not (self.path / META_FILE).exists():
                raise DataFormatError(f"no knowledge base at {self.path}; create one with "
                                      f"'linkkb import FILE --kb {self.path}'")
            self.path.mkdir(parents=True, exist_ok=True)
            self._lock = kbfolder.FolderLock(self.path, exclusive=not self.read_only, timeout=lock_timeout,
                                             report=report, what="a write (import)").acquire()
        try:
            if self.path is not None:
                recover(self.path)          # finish or drop what a killed write left (kb/staging.py)
            self._open(schema, store, name, endpoint)
        except BaseException:
            self._release()
            raise
        self._lookup: dict[tuple[str, str], int] = {}
        self._set_encoding()

    def _open(self, schema, store, name, endpoint) -> None:
        meta = self._read_meta()
        if meta is not None:
            stored = Schema.from_dict(meta["schema"])
            if schema is not None and load_schema(schema) != stored:
                raise SchemaError(f"the KB at {self.path} uses schema {stored.name!r}, not "
                                  f"{load_schema(schema).name!r}; open it without a schema or use another folder")
            self.schema = stored
            self.name = name or meta.get("name", "")
            self.data_version = str(meta.get("data_version", ""))
            store = store or meta.get("store", "oxigraph")
            options = meta.get("store_options", {}) if store == meta.get("store") else {}
        else:
            self.schema = load_schema("link" if schema is None else schema)
            self.name = name
            options = {}
        if isinstance(store, Store):
            self.store: Store = store
        else:
            if endpoint is not None:
                options = {"endpoint": endpoint}
            local = self.path / STORE_DIR if self.path is not None and store != "sparql" else None
            self.store = open_store(store, local, read_only=self.read_only, **options)
        if self.path is not None and meta is None:
            self._write_meta()

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    # ---- persistence ----------------------------------------------------------------------------
    def _read_meta(self) -> dict | None:
        if self.path is None or not (self.path / META_FILE).exists():
            return None
        try:
            return json.loads((self.path / META_FILE).read_text())
        except json.JSONDecodeError as e:
            raise DataFormatError(f"{self.path / META_FILE} is corrupt: {e}") from None

    def _write_meta(self) -> None:
        assert self.path is not None
        self._check_writable()
        write_text(self.path / META_FILE, json.dumps(self.meta(), indent=1))     # temp file + rename

    def _check_writable(self) -> None:
        if self.read_only:
            raise StoreError(f"the KB at {self.path} is open read-only; open it without read_only to change it")

    def _data_changed(self) -> None:
        """A new data version, written BEFORE the observed facts change: a crash in between can make
        a stored model look stale, never fresh."""
        self.data_version = uuid.uuid4().hex
        if self.path is not None:
            self._write_meta()

    def close(self) -> None:
        """Flush and release the store and the folder's lock (an on-disk KB can then be reopened)."""
        try:
            self.store.close()
        finally:
            self._release()

    def __enter__(self) -> "KnowledgeBase":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        where = f", path={str(self.path)!r}" if self.path else ""
        return f"KnowledgeBase(schema={self.schema.name!r}, store={self.store.kind!r}{where})"

    @classmethod
    def from_sources(cls, paths: Sequence[str | Path] = (), schema: "str | Path | Schema" = "link",
                     store: str | None = None, path: str | Path | None = None, report=None,
                     progress: bool = False) -> "KnowledgeBase":
        """A KB holding data files (or the built-in household world when none are given)."""
        from .sources import load_observations

        sch, observations = load_observations(paths, schema, report)
        name = "household" if not paths else ",".join(Path(p).stem for p in paths)
        kb = cls(sch, store=store, path=path, name=name)
        kb.observe(observations, source="import" if paths else "builtin-world", progress=progress)
        return kb

    @classmethod
    def open(cls, path: str | Path | None = None, store: str | None = None, data: Sequence[str | Path] = (),
             schema: "str | Path | Schema" = "link", report=None, read_only: bool = True,
             lock_timeout: float = kbfolder.DEFAULT_LOCK_TIMEOUT) -> "KnowledgeBase":
        """An existing on-disk KB (``path``; read-only by default, so readers never block each
        other), or an in-memory KB of data files / the built-in world."""
        if path is not None:
            if data:
                raise DataFormatError("give either an on-disk KB (--kb) or data files (--data), not both; "
                                      "add files to a KB with 'linkkb import FILE --kb DIR'")
            if not (Path(path) / META_FILE).exists():
                raise DataFormatError(f"no knowledge base at {path}; create one with "
                                      f"'linkkb import FILE --kb {path}'")
            return cls(path=path, store=store, read_only=read_only, lock_timeout=lock_timeout, report=report)
        if not data and getattr(store, "kind", store) == "sparql":   # a remote store: its own facts
            return cls(None if str(schema) in ("link", "infer") else schema, store=store)
        return cls.from_sources(data, schema, store=store, report=report, progress=True)

    # ---- writing observations ------------------------------------------------------------------
    def _value_id(self, role: str, value: str) -> int:
        key = (role, value)
        gid = self._lookup.get(key)
        if gid is None:
            gid = self._lookup[key] = self.schema.value_id(role, value)
        return gid

    def _encode(self, o: Observation, where: str) -> list[int]:
        """Sorted unique value ids of an observation; raises naming the observation on bad input."""
        if not o.pairs:
            raise DataFormatError(f"{where} has no (role, value) pairs")
        lookup = self._lookup
        try:
            ids = sorted({lookup.get(p) or self._value_id(*p) for p in o.pairs})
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

    def _as_observations(self, items: "ObservationLike | Iterable[ObservationLike]", object_id: object,
                         time: str | None) -> list[Observation]:
        single = isinstance(items, (Observation, Mapping, str))
        out = []
        for x in ([items] if single else items):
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
                o = Observation(o.pairs, str(object_id), o.instance_id, o.time, o.source, o.iri)
            if time is not None and o.time is None:
                o = Observation(o.pairs, o.object_id, o.instance_id, time, o.source, o.iri)
            out.append(o)
        return out

    def observe(self, observations: "ObservationLike | Iterable[ObservationLike]", object_id: object = None,
                time: str | None = None, source: str | None = None, progress: bool = False,
                extra_lines: Sequence[str] = (), report=None) -> list[str]:
        """Store one or many observations; returns their node IRIs. ``report`` (a callable taking
        a string) is told when the validated batch goes to the store.

        Every observation is validated against the schema (synonyms resolved) before anything is
        written; then its quads are generated while the store reads them, in one transaction (so a
        big batch never sits in memory as text). An unknown
        role or value (:class:`UnknownRoleError` / :class:`UnknownValueError`, naming it and the
        nearest choices) leaves the KB exactly as it was. An observation without a time gets the
        current time; without an object id it is its own object.
        """
        from .ingest import ingest, numbered

        self._check_writable()
        items = self._as_observations(observations, object_id, time)
        if not items:
            return []
        done = ingest(self, numbered(items), source, extra_lines=extra_lines, keep_nodes=True, total=len(items),
                      progress=progress and len(items) >= 2000, report=report)
        return done.nodes

    # ---- what the one import path (linkkb.ingest) needs ------------------------------------------
    def check_writable(self) -> None:
        """Raise :class:`StoreError` when the KB is open read-only."""
        self._check_writable()

    @property
    def encoder(self) -> Encoder:
        """The N-Quads encoder of this KB's schema."""
        return self._encoder

    def validate(self, o: Observation, where: str) -> list[int]:
        """Sorted unique value ids of an observation (synonyms resolved); raises an error naming
        ``where`` and the nearest valid names when a role or value is unknown or repeated."""
        return self._encode(o, where)

    def held(self, iris: Sequence[str]) -> set[str]:
        """Which of ``iris`` are observations in the KB."""
        return self._held(iris) if iris else set()

    def holds_node(self, iri: str) -> bool:
        """Whether the store holds any triple about ``iri``."""
        return bool(self.store.query(f"ASK {{ GRAPH ?g {{ <{check_iri(iri)}> ?p ?o }} }}"))

    def delete_nodes(self, iris: Sequence[str]) -> None:
        """Delete every triple about each of ``iris`` (undoing a write)."""
        for start in range(0, len(iris), 2000):
            chunk = " ".join(f"<{i}>" for i in iris[start:start + 2000])
            self.store.update(f"DELETE {{ GRAPH ?g {{ ?s ?p ?o }} }} WHERE {{ VALUES ?s {{ {chunk} }} "
                              f"GRAPH ?g {{ ?s ?p ?o }} }}")

    def meta(self, new_data_version: bool = False) -> dict:
        """The content of kb.json for the KB as it is (with a fresh data version when asked)."""
        meta = {"format": 1, "name": self.name, "store": self.store.kind,
                "data_version": uuid.uuid4().hex if new_data_version else self.data_version,
                "schema": self.schema.to_dict()}
        if hasattr(self.store, "options"):            # a remote store's URLs (never its credentials)
            meta["store_options"] = self.store.options()
        return meta

    def new_data_version(self) -> None:
        """A new data version, written BEFORE the observed facts change in place: a crash in between
        can make a stored model look stale, never fresh."""
        self._data_changed()

    def observe_readings(self, observation: ObservationLike, readings: Sequence, run: str | None = None) -> str:
        """Store an observation merged from sensor readings, with each reading's sensor, confidence
        and time as PROV-O (see :mod:`linkkb.sensors`); one write. Returns the observation IRI."""
        from .sensors import observe_readings

        return observe_readings(self, self._as_observations(observation, None, None)[0], readings, run)

    def observe_change(self, object_id: object, changes: Mapping[str, Any], time: str | None = None,
                       source: str | None = None) -> str:
        """A new time-stamped observation of an object: its current state with some mutable roles
        changed (``kb.observe_change(17, {"location": "in cabinet"})``). Returns the node IRI."""
        current = self.observations(object_id, latest=True)
        if not current:
            raise QueryError(f"no observation of object {object_id!r} to change")
        changed = {}
        for role, value in changes.items():
            r = self.schema.role(role)
            if not r.mutable:
                mutable = [x.name for x in self.schema.roles if x.mutable]
                raise QueryError(f"role {r.name!r} is not mutable (mutable roles: {', '.join(mutable)})")
            changed[r.name] = [value] if isinstance(value, str) else list(value)
        pairs = [(r, v) for r, v in current[0].pairs if r not in changed]
        pairs += [(r, v) for r, vs in changed.items() for v in vs]
        return self.observe(Observation.make(pairs, object_id, time=time, source=source))[0]

    # ---- reading observations ------------------------------------------------------------------
    def _records(self, object_id: object = None) -> list[_Record]:
        props: dict[str, list] = {}
        typed: set[str] = set()
        if object_id is None:
            triples = self.store.triples(ns.OBSERVED_GRAPH)
        else:
            rows = self.store.query(f"SELECT ?s ?p ?o WHERE {{ GRAPH <{ns.OBSERVED_GRAPH}> {{ "
                                    f"?s <{ns.OF_OBJECT}> <{object_iri(object_id)}> ; ?p ?o }} }}")
            triples = ((r["s"], r["p"], r["o"]) for r in rows)
        for s, p, o in triples:
            if p == ns.RDF_TYPE:
                if o == ns.OBSERVATION:
                    typed.add(s)
                continue
            props.setdefault(s, []).append((p, o))
        out = []
        decode = self._encoder.decode_parts
        for node in typed:
            ids, object_id, instance_id, time, source = decode(node, props.get(node, []))
            out.append(_Record(node, ids, object_id or node, instance_id, time or "", source))
        out.sort(key=lambda r: (r.time, _natural(r.instance_id), r.node))
        return out

    def _observation(self, r: _Record) -> Observation:
        return Observation(tuple(self.schema.value_name(g) for g in r.ids), r.object_id, r.instance_id,
                           r.time, r.source, r.node)

    def observations(self, object_id: object = None, latest: bool = False) -> list[Observation]:
        """Stored observations, oldest first (of one object when ``object_id`` is given).

        ``latest=True``: only each object's current state, its most recent observation (a moved cup
        is a newer observation of the same object; the older ones stay in :meth:`history`).
        Observations with the same time are ordered by instance id, then node IRI.
        """
        records = self._records(object_id)
        if latest:
            last: dict[str, _Record] = {}
            for r in records:
                last[r.object_id] = r
            records = sorted(last.values(), key=lambda r: (r.time, _natural(r.instance_id), r.node))
        return [self._observation(r) for r in records]

    def history(self, object_id: object) -> list[Observation]:
        """Every observation of one object, oldest first."""
        return self.observations(object_id)

    def dataset(self) -> Dataset:
        """The observed facts (never predictions) as a training :class:`Dataset`. Its name is the
        KB's name, else the one source every observation came from (the built-in world's
        observations come from ``household``), so reasoners made for one data set know it."""
        records = self._records()
        rows = [np.asarray(r.ids, dtype=np.int64) for r in records]
        sources = {r.source for r in records}
        name = self.name or (next(iter(sources)) or "" if len(sources) == 1 else "")
        return Dataset(self.schema, rows, np.array([r.object_id for r in records], dtype=object),
                       np.array([r.instance_id if r.instance_id is not None else r.node for r in records],
                                dtype=object), name)

    def __len__(self) -> int:
        rows = self.store.query(f"SELECT (COUNT(?s) AS ?n) WHERE {{ GRAPH <{ns.OBSERVED_GRAPH}> "
                                f"{{ ?s a lk:Observation }} }}")
        return int(rows[0]["n"])

    # ---- SPARQL ----------------------------------------------------------------------------------
    def sparql(self, query: str, timeout: float | None = 30.0, allow_service: bool = False,
               reasoner: "str | Any | None" = None) -> "SelectResult | bool | list[tuple]":
        """Run a read-only SPARQL query over observed and predicted facts (the default graph is their
        union; the prefixes lk, val, prov, rdf, rdfs, skos, xsd are predeclared). SELECT -> rows
        (dicts of python values: IRIs as :class:`linkkb.store.IRI` strings, numbers as int/float),
        ASK -> bool, CONSTRUCT/DESCRIBE -> list of (s, p, o).

        Updates are refused by name; ``SERVICE`` (a call to another endpoint over the network) only
        with ``allow_service=True``; after ``timeout`` seconds (None: no limit) the query is abandoned
        with a :class:`QueryError`, and Ctrl-C returns at once (see :mod:`linkkb.sparql_guard`).

        With ``reasoner``, the query may call it inline: ``lk:predict(?obs, lk:location)``,
        ``lk:probability(?obs, lk:location, ?value)`` (:mod:`linkkb.sparql_functions`; in-process
        stores only)."""
        from .sparql_guard import check, run_with_timeout

        check(query, allow_service=allow_service)
        functions = None
        if reasoner is not None:
            from .sparql_functions import IN_PROCESS, reasoner_functions

            if self.store.kind not in IN_PROCESS:
                raise QueryError(f"a {self.store.kind!r} store runs SPARQL in another process and cannot call a "
                                 "reasoner inline; write the answers with kb.infer(...) and query lk:Prediction facts")
            functions = reasoner_functions(self, reasoner)

        def run():
            try:
                return self.store.query(query, functions=functions) if functions else self.store.query(query)
            except OSError as e:           # e.g. a SERVICE endpoint that cannot be reached
                why = str(e)               # (raised outside the handler: the store's result objects
            raise QueryError(f"the query failed: {why}")   # must not travel to another thread)

        return run_with_timeout(run, timeout)

    # ---- predictions ------------------------------------------------------------------------------
    def _exists(self, iri: str) -> str | None:
        check_iri(iri)
        rows = self.store.query(f"SELECT ?t WHERE {{ GRAPH ?g {{ <{iri}> a ?t }} }}")
        types = {str(r["t"]) for r in rows}
        for t in (ns.OBSERVATION, ns.PREDICTION):
            if t in types:
                return t
        return None

    def write_predictions(self, about: str, distribution: Distribution, run: "Run | str | None" = None,
                          top_k: int | None = None) -> list[str]:
        """Write a distribution as lk:Prediction nodes about an observation (one per value, ranked
        1..n, ``top_k`` limits how many); returns their IRIs. ``run`` names the provenance: a
        :class:`linkkb.rdf_io.Run`, a run name, or None for a fresh run named after the reasoner."""
        self._check_writable()
        if self._exists(about) != ns.OBSERVATION:
            raise QueryError(f"<{about}> is not an observation of this KB; predictions must be about one")
        if run is None:
            run = Run(new_iri(ns.RUN_PREFIX + (distribution.reasoner or "prediction") + "-"),
                      label=f"{distribution.reasoner or 'unknown'} answer", reasoner=distribution.reasoner)
        elif isinstance(run, str):
            run = Run(run_iri(run), label=run, reasoner=distribution.reasoner)
        stamp = now()
        lines = list(run.lines(ns.PREDICTED_GRAPH))
        nodes = []
        items = distribution.top(top_k if top_k is not None else len(distribution))
        for rank, (value, prob) in enumerate(items, 1):
            values = value if isinstance(value, tuple) else (value,)
            ids = [self.schema.value_id(r, v) for r, v in zip(distribution.roles, values)]
            node = new_iri(ns.PRED_PREFIX)
            lines.extend(self._encoder.prediction(node, about, ids, prob, rank, run.iri, stamp))
            nodes.append(node)
        self.store.add_nquads(lines)
        return nodes

    def predictions(self, about: str | None = None) -> list[dict]:
        """Stored predictions (about one observation when given): about, values, probability, rank, run."""
        where = f"VALUES ?about {{ <{about}> }}" if about else ""
        rows = self.store.query(f"""
            SELECT ?p ?about ?value ?prob ?rank ?run WHERE {{ GRAPH <{ns.PREDICTED_GRAPH}> {{
              ?p a lk:Prediction ; lk:about ?about ; lk:value ?value ; lk:probability ?prob ;
                 lk:rank ?rank ; prov:wasGeneratedBy ?run }} {where} }}""")
        out: dict[str, dict] = {}
        for r in rows:
            d = out.setdefault(str(r["p"]), {"iri": str(r["p"]), "about": str(r["about"]), "values": [],
                                             "probability": r["prob"], "rank": r["rank"], "run": str(r["run"])})
            gid = self._encoder.iri_to_id.get(str(r["value"]))
            if gid is not None:
                d["values"].append(self.schema.value_name(gid))
        for d in out.values():
            d["values"].sort(key=lambda rv: self.schema.role_id(rv[0]))
        return sorted(out.values(), key=lambda d: (d["about"], d["run"], d["rank"]))

    def retract(self, iri: str) -> int:
        """Remove an observation (with the predictions about it) or a prediction; returns how many
        triples went. Raises :class:`QueryError` when the IRI is neither."""
        self._check_writable()
        kind = self._exists(iri)
        if kind is None:
            raise QueryError(f"nothing to retract: <{iri}> is neither an observation nor a prediction of this KB")
        if kind == ns.OBSERVATION:
            self._data_changed()
        before = self.store.count()
        self.store.update(f"""
            DELETE {{ GRAPH ?g {{ ?s ?p ?o }} }} WHERE {{
              {{ VALUES ?s {{ <{iri}> }} }} UNION {{ GRAPH <{ns.PREDICTED_GRAPH}> {{ ?s lk:about <{iri}> }} }}
              GRAPH ?g {{ ?s ?p ?o }} }}""")
        return before - self.store.count()

    # ---- import / export ----------------------------------------------------------------------------
    def import_file(self, paths: "str | Path | Sequence[str | Path]", schema: "str | Path | Schema | None" = None,
                    progress: bool = False, report=None) -> ImportResult:
        """Import data files (JSONL, LINK pickle, Turtle, N-Quads, N-Triples, TriG, JSON-LD) in one
        transaction: a bad row anywhere, Ctrl-C or SIGTERM leave the KB as it was. ``schema``: None
        or the KB's own schema; ``"infer"`` only into an empty KB (which then takes the inferred schema).

        Importing is idempotent, by one rule for every format: an observation is known by its node
        IRI, which RDF files and linkkb's JSONL exports carry; an observation without one gets an
        IRI made from its content (object id, instance id, time as given, canonical pairs, and how
        many identical ones came before it in the same import). Observations the KB already holds
        are skipped and counted (``result.skipped``). Returns how many were added."""
        from .ingest import ingest, located, numbered
        from .sources import load_observations

        self._check_writable()
        paths = [paths] if isinstance(paths, (str, Path)) else list(paths)
        if not paths:
            raise DataFormatError("no files to import")
        if schema is not None and str(schema) == "infer":
            if len(self) > 0:
                raise SchemaError(f"this KB already holds observations under schema {self.schema.name!r}; "
                                  "--schema infer only applies to a new KB")
            sch, observations = load_observations(paths, "infer", report)
            items = numbered(observations)
        else:
            if schema is not None and load_schema(schema) != self.schema:
                raise SchemaError(f"this KB uses schema {self.schema.name!r}, not {load_schema(schema).name!r}")
            sch, items, observations = self.schema, located(paths, self.schema), None
        if sch is not self.schema:
            self.schema = sch               # kb.json follows with the data (staged: in one commit)
            self._set_encoding()
            self._models.clear()
        if not self.name:
            self.name = ",".join(Path(p).stem for p in paths)
        done = ingest(self, items, f"import-{uuid.uuid4().hex[:12]}", skip_held=True, content_iris=True,
                      total=len(observations) if observations is not None else None, progress=progress,
                      report=report)
        if self.path is not None:
            self._write_meta()
        return ImportResult(done.added, done.skipped)

    def _held(self, iris: Iterable[str]) -> set[str]:
        """Which of ``iris`` are observations in the KB."""
        iris = [check_iri(i) for i in iris]
        held: set[str] = set()
        for start in range(0, len(iris), 5000):
            chunk = " ".join(f"<{i}>" for i in iris[start:start + 5000])
            rows = self.store.query(f"SELECT ?s WHERE {{ VALUES ?s {{ {chunk} }} GRAPH <{ns.OBSERVED_GRAPH}> "
                                    f"{{ ?s a lk:Observation }} }}")
            held.update(str(r["s"]) for r in rows)
        return held

    def _set_encoding(self) -> None:
        self._encoder = Encoder(self.schema)
        self._lookup.clear()
        self._role_of = self.schema.value_role.tolist()
        self._single = [not r.multi_valued for r in self.schema.roles]

    def _set_schema(self, schema: Schema) -> None:
        self.schema = schema
        self._set_encoding()
        self._models.clear()
        if self.path is not None:
            self._write_meta()

    def export(self, path: str | Path, format: str | None = None, predictions: bool = True) -> Path:
        """Write the KB to a file: ``nq`` (N-Quads, both graphs), ``trig``, ``ttl`` / ``nt`` (graphs
        merged) or ``jsonl`` (observations only). The format defaults to the file's suffix."""
        path = Path(path)
        fmt = export_format(path, format)
        if fmt == "jsonl":
            export_jsonl(self.observations(), path)
            return path
        graphs = [ns.OBSERVED_GRAPH] + ([ns.PREDICTED_GRAPH] if predictions else [])
        self.store.dump(path, fmt, graphs)
        return path

    # ---- statistics ----------------------------------------------------------------------------------
    def stats(self) -> KBStats:
        """Counts of observations, objects, triples, predictions, and per role."""
        g = f"<{ns.OBSERVED_GRAPH}>"
        head = self.store.query(f"""SELECT (COUNT(DISTINCT ?s) AS ?n) (COUNT(DISTINCT ?obj) AS ?objects)
            WHERE {{ GRAPH {g} {{ ?s a lk:Observation ; lk:ofObject ?obj }} }}""")[0]
        per_role = self.store.query(f"""SELECT ?p (COUNT(DISTINCT ?s) AS ?n) (COUNT(DISTINCT ?v) AS ?nv)
            WHERE {{ GRAPH {g} {{ ?s a lk:Observation ; ?p ?v }} }} GROUP BY ?p""")
        npred = self.store.query(f"SELECT (COUNT(?p) AS ?n) WHERE {{ GRAPH <{ns.PREDICTED_GRAPH}> "
                                 f"{{ ?p a lk:Prediction }} }}")[0]["n"]
        used = {str(r["p"]): (int(r["n"]), int(r["nv"])) for r in per_role}
        roles = [RoleStats(r.name, *used.get(ns.role_iri(r.name), (0, 0)), len(r.values)) for r in self.schema.roles]
        return KBStats(int(head["n"] or 0), int(head["objects"] or 0), self.store.count(),
                       self.store.count(ns.OBSERVED_GRAPH), self.store.count(ns.PREDICTED_GRAPH), int(npred or 0),
                       self.store.kind, self.schema.name, roles)

    # ---- reasoners ------------------------------------------------------------------------------------
    def train(self, name: str, seed: int = 0, valid: float | None = None, holdout: float = 0.0,
              save: bool | None = None, progress: bool = False, distributed: bool = False, **config: Any):
        """Train reasoner ``name`` (looked up in the registry) on :meth:`dataset`; cached for ask.

        The model learns from every observation except two object-level splits (see
        :mod:`linkkb.fitting`): ``valid``, the fraction of objects kept for early stopping and model
        selection (default: 0.1 when the KB holds at least 20 objects, else none), and ``holdout``,
        a test fraction (default none) whose missing-one MRR is reported in :meth:`training`.
        ``save`` (default: when the KB is a folder) stores the model in ``DIR/models/<name>/`` with the data version it saw.
        ``distributed``: data-parallel over the processes torchrun started (see :func:`linkkb.fitting.fit`);
        pass ``save`` True on rank 0 only."""
        from .fitting import fit

        data = self.dataset()
        if len(data) == 0:
            raise ReasonerError(f"cannot train {name!r}: the KB holds no observations")
        model, info = fit(name, data, seed=seed, valid=valid, holdout=holdout, progress=progress,
                          distributed=distributed, **config)
        self._trained_on[name] = {"reasoner": name, "data_version": self.data_version, "observations": len(data),
                                  "trained_at": now(), "info": info}
        self._models[name] = model
        self._model_hash.pop(name, None)
        if save if save is not None else self.path is not None:
            if self.path is None:
                raise ReasonerError("save=True needs an on-disk KB (path=...)")
            kbfolder.save_model(self.path, model, self._trained_on[name])
        return model

    def training(self, name: str) -> dict:
        """What the current model of ``name`` was trained on: data version, observations, time, and
        ``info`` (split sizes; ``holdout_mrr`` when a holdout was kept). Empty if unknown."""
        return dict(self._trained_on.get(name, {}))

    def use(self, model_dir: str | Path):
        """Answer with a saved model folder (refused if trained on another schema); returns it."""
        from linkkb.reasoners.base import WEIGHTS_FILE
        from linkkb.reasoners.loading import load_model

        model = load_model(model_dir, schema=self.schema, answer_only=True)   # no torch to answer
        self._models[model.name] = model
        self._model_hash[model.name] = hashlib.sha256((Path(model_dir) / WEIGHTS_FILE).read_bytes()).hexdigest()
        return model

    def stored_models(self) -> list[str]:
        """Reasoners with a model stored in the KB folder."""
        return kbfolder.stored_models(self.path) if self.path is not None else []

    def model_status(self, name: str) -> dict | None:
        """The stored model of ``name`` in the KB folder: ``path``, ``observations``, ``trained_at``,
        ``stale`` (the observations changed since it was trained); None when there is none."""
        if self.path is None:
            return None
        sm = kbfolder.stored_model(self.path, name)
        if sm is None:
            return None
        return {"path": sm.path, "observations": sm.observations, "trained_at": sm.trained_at,
                "stale": sm.data_version != self.data_version, "info": sm.info}

    def _load_stored(self, name: str):
        from linkkb.reasoners.base import WEIGHTS_FILE
        from linkkb.reasoners.loading import load_model

        status = self.model_status(name)
        if status is None:
            return None
        model = load_model(status["path"], schema=self.schema, answer_only=True)
        if status["stale"]:
            warnings.warn(StaleModelWarning(
                f"the stored {name} model was trained on {status['observations']} observations at "
                f"{status['trained_at']}; the KB's observations have changed since (now {len(self)}). "
                f"Retrain it: linkkb train --kb {self.path} --reasoner {name}"), stacklevel=3)
        self._models[name] = model
        self._trained_on[name] = {"data_version": "" if status["stale"] else self.data_version,
                                  "observations": status["observations"], "trained_at": status["trained_at"],
                                  "info": status["info"]}
        self._model_hash[name] = hashlib.sha256((status["path"] / WEIGHTS_FILE).read_bytes()).hexdigest()
        return model

    def reasoner(self, name: str):
        """The reasoner ``name``: cached, else the model stored in the KB folder (with a
        :class:`StaleModelWarning` when the data changed since), else trained now (not stored)."""
        model = self._models.get(name)
        if model is None and self.path is not None:
            model = self._load_stored(name)
        return model if model is not None else self.train(name, save=False)

    def _hash(self, model) -> str:
        """The model hash (:func:`linkkb.reasoners.base.model_hash`: sha256 of the saved weights file)."""
        from linkkb.reasoners.base import model_hash

        h = self._model_hash.get(model.name) if self._models.get(model.name) is model else None
        if h is None:
            h = model_hash(model)
            if self._models.get(model.name) is model:
                self._model_hash[model.name] = h
        return h

    # ---- asking ----------------------------------------------------------------------------------------
    def ask(self, known: "Mapping | Sequence | str | Query", target: "str | Sequence[str] | None" = None,
            reasoner: "str | Any" = DEFAULT_REASONER, top_k: int | None = None, write: bool = False,
            about: str | None = None) -> Distribution:
        """Answer one query: the distribution over the target role's values (or, for several
        targets, over value tuples: p(a|k) p(b|a,k) ...). ``write=True`` stores the answer as
        predictions about the observation ``about``."""
        query = known if isinstance(known, Query) else Query.make(known, target if target is not None else ())
        if write and not about:
            raise QueryError("write=True needs about=IRI: the observation the predictions are about")
        self.check_query(query)                 # before a reasoner is trained for it
        model = self._resolve(reasoner)
        dist = self._answer(model, [query], top_k)[0]
        if write:
            from .answer import evidence_pairs

            evidence = tuple(self._encoder.value_iris[self._value_id(r, v)]
                             for r, v in evidence_pairs(self.schema, query))
            run = Run(new_iri(ns.RUN_PREFIX + model.name + "-"), label=f"{model.name} answer",
                      reasoner=model.name, version=model.version, model_hash=self._hash(model), evidence=evidence)
            self.write_predictions(about, dist, run)
        return dist

    def ask_many(self, queries: Sequence[QueryLike], reasoner: "str | Any" = DEFAULT_REASONER,
                 top_k: int | None = None) -> list[Distribution]:
        """Answer many queries with batched predict calls (one per target of the longest chain).
        A query is a :class:`Query`, a ``(known, target)`` tuple or ``{"known": ..., "target": ...}``."""
        qs = []
        for q in queries:
            if isinstance(q, Query):
                qs.append(q)
            elif isinstance(q, Mapping):
                qs.append(Query.make(q.get("known", {}), q.get("target", ())))
            else:
                qs.append(Query.make(*q))
        for q in qs:
            self.check_query(q)
        return self._answer(self._resolve(reasoner), qs, top_k)

    # ---- write-back, object search, active perception (kb/infer.py, kb/search.py, kb/active.py) ----
    def infer(self, objects: Sequence[object] | None = None, roles: "str | Sequence[str]" = ("room", "location"),
              reasoner: "str | Any" = DEFAULT_REASONER, top_k: int | None = 5, batch_size: int = 512,
              progress: bool = False):
        """Answer ``roles`` for each object's current state in batches and write the answers as
        predictions with PROV-O provenance, replacing this reasoner's earlier ones for the same
        object and role; observed roles are never predicted. See :mod:`linkkb.infer`."""
        from .infer import infer

        return infer(self, objects, roles, reasoner, top_k, batch_size, progress)

    def search(self, query: "Query | Mapping[str, Any]", reasoner: "str | Any" = DEFAULT_REASONER,
               top_k: int | None = 10, mode: str = "auto"):
        """Ranked (room, location) pairs for a description: the chain-rule joint where the reasoner's
        joint is exact, else the product of marginals (:mod:`linkkb.search`)."""
        from .search import search

        return search(self, query, reasoner, top_k, mode)

    def next_best_observation(self, known: "Mapping | Query", target: str, actions: Mapping[str, float],
                              reasoner: "str | Any" = DEFAULT_REASONER):
        """The sensing action (a role it reveals -> its cost) with the most expected information
        gain about ``target`` per unit cost (:mod:`linkkb.active`)."""
        from .active import next_best_observation

        return next_best_observation(self, known, target, actions, reasoner)

    def current(self, object_id: object, role: str, reasoner: str | None = None):
        """An object's role as a planner should read it: observed beats predicted (:func:`linkkb.infer.current`)."""
        from .infer import current

        return current(self, object_id, role, reasoner)

    def check_query(self, query: Query) -> None:
        """Raise :class:`QueryError` (or an unknown-name error with suggestions) if the query cannot
        be answered under this schema; nothing is trained or asked."""
        from .answer import plan_query

        if not isinstance(query, Query):
            raise QueryError(f"not a query: {query!r}")
        plan_query(self.schema, query, self._value_id)

    def _resolve(self, reasoner):
        if isinstance(reasoner, str):
            return self.reasoner(reasoner)
        if hasattr(reasoner, "predict") and hasattr(reasoner, "schema"):
            if reasoner.schema != self.schema:
                raise ReasonerError(f"reasoner {reasoner!r} was made for another schema")
            return reasoner
        raise ReasonerError(f"not a reasoner: {reasoner!r}")

    def _answer(self, model, queries: Sequence[Query], top_k: int | None) -> list[Distribution]:
        """Soft evidence (beliefs and likelihoods) and the chain rule over the targets: see
        :mod:`linkkb.answer`; one batched predict call per chain step."""
        from .answer import answer_queries

        return answer_queries(model, self.schema, queries, top_k, self._value_id)
