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

from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence, Union

from linkkb.ontology import Dataset, DataFormatError, Distribution, Observation, Query, QueryError, Schema

from linkkb.store import folder as kbfolder
from linkkb.store import served
from linkkb.arguments import iterable_arg, path_arg
from linkkb.store.staging import recover
from linkkb.facts import predictions as kbpredictions
from linkkb.facts import reading, writing
from linkkb.facts.writing import ImportResult
from linkkb.facts.core import Facts
from linkkb.facts.dataset import read_dataset
from linkkb.facts.encoding import ObservationLike, as_observations
from linkkb.memory.objects import memory_of, memory_reasoner, observed_more
from linkkb.models.cache import TRAIN_DEFAULT, ModelCache, StaleModelWarning
from linkkb.facts.rdf import Run, now
from linkkb.facts.reading import KBStats, RoleStats
from linkkb.store.base import SelectResult, Store

if TYPE_CHECKING:
    from linkkb.models.answer import Plan

__all__ = ["ImportResult", "KBStats", "KnowledgeBase", "ObservationLike", "QueryLike",
           "RoleStats", "StaleModelWarning"]

META_FILE = kbfolder.META_FILE

QueryLike = Union[Query, Mapping[str, Any], tuple]


class KnowledgeBase:
    """Observations, predictions and reasoners over one schema and one RDF store.

    ``schema``: ``"link"`` (default for a new KB), a Schema, or a schema file. ``store``: ``"oxigraph"``
    (default), ``"memory"`` (rdflib), ``"sparql"`` (a remote SPARQL 1.1 store at ``endpoint``; see
    :mod:`linkkb.store.remote`) or a :class:`Store` object. ``path``: a folder for an on-disk KB
    (Oxigraph, or kb.json and models beside a remote store); reopening it restores its schema and facts.
    """

    def __init__(self, schema: "str | Path | Schema | None" = None, store: "str | Store | None" = None,
                 path: str | Path | None = None, name: str = "", endpoint: str | None = None,
                 read_only: bool = False, lock_timeout: float = kbfolder.DEFAULT_LOCK_TIMEOUT,
                 report=None) -> None:
        """``read_only=True`` opens an existing on-disk KB for reading: any number of readers share
        it. A writer (the default) holds the folder alone; while others use it, it tells ``report``
        (a callable taking a string) once and waits up to ``lock_timeout`` seconds. While a server
        owns the folder, a reader reads through it and a writer is refused (:mod:`linkkb.store.served`)."""
        path = path_arg(path, "path") if path is not None else None
        read_only = bool(read_only and path is not None)
        self._lock: kbfolder.FolderLock | None = None
        owner = served.owner_for(path, read_only)
        store = served.served_store(owner) if owner is not None and not isinstance(store, Store) else store
        if path is not None and owner is None:
            self._lock = kbfolder.lock_folder(path, read_only, lock_timeout, report)
        try:
            if path is not None and owner is None:
                recover(path)          # finish or drop what a killed write left (kb/store/staging.py)
            self.facts = Facts.open(path, schema, store, name, endpoint, read_only)
        except BaseException:
            self._release()
            raise
        self.models = ModelCache(self.facts)

    # ---- the state: the facts (store, schema, data version) and the models ---------------------------
    store = property(lambda self: self.facts.store, doc="The RDF store (:class:`linkkb.store.base.Store`).")
    schema = property(lambda self: self.facts.schema, doc="The schema the KB's observations follow.")
    path = property(lambda self: self.facts.path, doc="The KB folder, or None for an in-memory KB.")
    name = property(lambda self: self.facts.name, doc="The KB's name (training data sets are named after it).")
    read_only = property(lambda self: self.facts.read_only, doc="Whether the KB was opened read-only.")
    data_version = property(lambda self: self.facts.data_version,
                            doc="Changes whenever the observed facts change; stored models record the one they saw.")
    writes = property(lambda self: self.facts.writes, doc="Committed observation writes through this object.")

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None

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
        from linkkb.io.sources import load_observations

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
    def observe(self, observations: "ObservationLike | Iterable[ObservationLike]", object_id: object = None,
                time: str | None = None, source: str | None = None, progress: bool = False,
                extra_lines: Sequence[str] = (), report=None) -> list[str]:
        """Store one or many observations; returns their node IRIs. ``report`` (a callable taking
        a string) is told when the validated batch goes to the store.

        Every observation is validated against the schema (synonyms resolved) before anything is
        written; then its quads are generated while the store reads them, in one transaction (so a
        big batch never sits in memory as text). An unknown role or value (naming it and the nearest
        choices) or a bad time leaves the KB exactly as it was. An observation without a time is
        stored untimed (docs/object-memory.md); without an object id it is its own object.
        """
        from linkkb.io.ingest import ingest, numbered

        self.facts.check_writable()
        items = as_observations(observations, object_id, time)
        if not items:
            return []
        before, done = self.data_version, ingest(self.facts, numbered(items), source, extra_lines=extra_lines,
                                                 keep_nodes=True, total=len(items),
                                                 progress=progress and len(items) >= 2000, report=report)
        observed_more(self.facts, before, items, done)             # object memory folds them in
        return done.nodes

    def observe_readings(self, observation: ObservationLike, readings: Sequence, run: str | None = None) -> str:
        """Store an observation merged from sensor readings, with each reading's sensor, confidence
        and time as PROV-O (see :mod:`linkkb.io.sensors`); one write. Returns the observation IRI."""
        from linkkb.io.sensors import observe_readings

        return observe_readings(self.facts, as_observations(observation)[0], readings, run)

    def observe_change(self, object_id: object, changes: Mapping[str, Any], time: str | None = None,
                       source: str | None = None) -> str:
        """A new time-stamped observation of an object: its current state with some mutable roles
        changed (``kb.observe_change(17, {"location": "in cabinet"})``) at ``time`` (default: now)."""
        return self.observe(writing.changed_observation(self.facts, object_id, changes, time or now(), source))[0]

    # ---- reading observations (kb/facts/reading.py) ----------------------------------------------------
    def observations(self, object_id: object = None, latest: bool = False) -> list[Observation]:
        """Stored observations, oldest first (of one object when ``object_id`` is given).

        ``latest=True``: only each object's current state, its most recent observation (a moved cup
        is a newer observation of the same object; the older ones stay in :meth:`history`).
        Observations with the same time are ordered by instance id, then node IRI.
        """
        return reading.observations(self.facts, object_id, latest)

    def history(self, object_id: object) -> list[Observation]:
        """Every observation of one object, oldest first."""
        return self.observations(object_id)

    def dataset(self) -> Dataset:
        """The observed facts (never predictions) as a training :class:`Dataset`. Its name is the
        KB's name, else the one source every observation came from (the built-in world's
        observations come from ``household``), so reasoners made for one data set know it."""
        return read_dataset(self.facts)

    def __len__(self) -> int:
        return reading.count_observations(self.facts)

    def stats(self) -> KBStats:
        """Counts of observations, objects, triples, predictions, and per role."""
        return reading.stats(self.facts)

    # ---- SPARQL ----------------------------------------------------------------------------------
    def sparql(self, query: str, timeout: float | None = 30.0, allow_service: bool = False,
               reasoner: "str | Any | None" = None, terms: bool = False, default_graph: Sequence[str] | None = None,
               named_graphs: Sequence[str] | None = None,
               base_iri: str | None = None) -> "SelectResult | bool | list[tuple]":
        """Run a read-only SPARQL query over observed and predicted facts (the default graph is their
        union; the prefixes lk, val, prov, rdf, rdfs, skos, xsd are predeclared). SELECT -> rows
        (dicts variable -> value, None where unbound, with ``.variables``), ASK -> bool,
        CONSTRUCT/DESCRIBE -> list of (s, p, o).

        Values are lossless Python values by default (IRIs as :class:`linkkb.store.base.IRI`, language
        tags and datatypes kept: see :mod:`linkkb.sparql.results`), because planners use them as
        numbers, dates and strings at once; ``terms=True`` gives the pyoxigraph terms themselves
        (``NamedNode``, ``Literal``, ``BlankNode``; graphs as ``Triple``), which
        :func:`linkkb.sparql.results.serialize` writes in any standard format.
        ``default_graph`` / ``named_graphs``: the protocol dataset (graph IRIs; it replaces the
        query's FROM / FROM NAMED); ``base_iri`` resolves relative IRIs.

        Updates are refused by name (use :meth:`update`); ``SERVICE`` (a call to another endpoint
        over the network) only with ``allow_service=True``; after ``timeout`` seconds (None: no
        limit) the query is abandoned with a :class:`QueryError`, and Ctrl-C returns at once (see
        :mod:`linkkb.sparql.guard`).

        With ``reasoner``, the query may call it inline: ``lk:predict(?obs, lk:location)``,
        ``lk:probability(?obs, lk:location, ?value)`` (:mod:`linkkb.sparql.functions`; in-process
        stores only)."""
        from linkkb.sparql.guard import guarded_query

        return guarded_query(self.facts, query, timeout, allow_service, reasoner, self.models, terms=terms,
                             default_graph=default_graph, named_graphs=named_graphs, base_iri=base_iri)

    def update(self, sparql: str, allow_network: bool = False, using_graphs: Sequence[str] = (),
               using_named_graphs: Sequence[str] = (), base_iri: str | None = None) -> int:
        """Run a SPARQL 1.1 update on the KB; returns how many observed facts it added or removed.

        Tried first on a staged copy of the store and made only if every observation it touched is
        still valid under the schema: a refused update (:class:`QueryError`) changes nothing.
        ``LOAD`` and ``SERVICE`` are refused unless ``allow_network``. A change of the observed
        facts gives a new ``data_version`` (stored models become stale). ``using_graphs`` /
        ``using_named_graphs``: the protocol's update dataset; ``base_iri`` resolves relative IRIs
        (see :mod:`linkkb.sparql.update`)."""
        from linkkb.sparql.update import apply_update

        return apply_update(self.facts, sparql, allow_network, using_graphs, using_named_graphs, base_iri)

    # ---- predictions (kb/facts/predictions.py) -----------------------------------------------------------
    def write_predictions(self, about: str, distribution: Distribution, run: "Run | str | None" = None,
                          top_k: int | None = None) -> list[str]:
        """Write a distribution as lk:Prediction nodes about an observation (one per value, ranked
        1..n, ``top_k`` limits how many); returns their IRIs. ``run`` names the provenance: a
        :class:`linkkb.facts.rdf.Run`, a run name, or None for a fresh run named after the reasoner."""
        return kbpredictions.write_predictions(self.facts, about, distribution, run, top_k)

    def predictions(self, about: str | None = None) -> list[dict]:
        """Stored predictions (about one observation when given): about, values, probability, rank, run."""
        return kbpredictions.predictions(self.facts, about)

    def retract(self, iri: str) -> int:
        """Remove an observation (with the predictions about it) or a prediction; returns how many
        triples went. Raises :class:`QueryError` when the IRI is neither."""
        return kbpredictions.retract(self.facts, iri)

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
        from linkkb.io.ingest import import_files

        paths = ([paths] if isinstance(paths, (str, Path)) else
                 list(iterable_arg(paths, "import_file", "a path or a list of paths")))
        return import_files(self.facts, [path_arg(p, "a file to import") for p in paths], schema, progress, report)

    def held(self, iris: Iterable[str]) -> set[str]:
        """Which of ``iris`` are observations in the KB: a client that retries a write asks this to
        store nothing twice (the HTTP service's ``Idempotency-Key``)."""
        return writing.held(self.store, iris)

    def export(self, path: str | Path, format: str | None = None, predictions: bool = True) -> "Path | str":
        """Write the KB to a file (``"-"``: standard output): ``nq`` (N-Quads, both graphs), ``trig``,
        ``ttl`` / ``nt`` (graphs merged) or ``jsonl`` (observations only). The format defaults to the
        file's suffix (N-Quads for ``"-"``); links, devices and FIFOs are refused (:mod:`linkkb.io.export`)."""
        from linkkb.io.export import export

        return export(self.facts, path, format, predictions)

    # ---- reasoners (kb/models/cache.py) ----------------------------------------------------------------
    def train(self, name: str | None = None, seed: int = 0, valid: float | None = None, holdout: float = 0.0,
              save: bool | None = None, progress: bool | None = None, distributed: bool = False, **config: Any):
        """Train reasoner ``name`` (looked up in the registry) on :meth:`dataset`; cached for ask.

        The model learns from every observation except two object-level splits (see
        :mod:`linkkb.models.fitting`): ``valid``, the fraction of objects kept for early stopping and model
        selection (default: 0.1 when the KB holds at least 20 objects, else none), and ``holdout``,
        a test fraction (default none) whose missing-one MRR is reported in :meth:`training`.
        ``save`` (default: when the KB is a folder) stores the model in ``DIR/models/<name>/`` with the data version it saw.
        ``distributed``: data-parallel over the processes torchrun started (see :func:`linkkb.models.fitting.fit`);
        pass ``save`` True on rank 0 only. ``progress``: a progress bar (default: when stderr is a terminal).
        Without ``name``: ``auto`` (link-ar when ``distributed``), which then answers by default
        (:meth:`default_reasoner`)."""
        if name is None:
            name = "link-ar" if distributed else TRAIN_DEFAULT
        return self.models.train(name, save, seed=seed, valid=valid, holdout=holdout, progress=progress,
                                      distributed=distributed, **config)

    def training(self, name: str) -> dict:
        """What the current model of ``name`` was trained on: data version, observations, time, and
        ``info`` (split sizes; ``holdout_mrr`` when a holdout was kept). Empty if unknown."""
        return dict(self.models.trained_on.get(name, {}))

    def use(self, model_dir: str | Path, reasoner: str | None = None):
        """Answer with a saved model folder (refused if trained on another schema, or, with
        ``reasoner``, if it holds another reasoner's model); returns it. It answers by default from
        now on (:meth:`default_reasoner`)."""
        return self.models.use(model_dir, reasoner, chosen=True)

    def default_reasoner(self) -> str:
        """The reasoner that answers when none is named, on every surface: the most recently trained
        static model (trained here or stored in the KB folder), else ``cooccur``, which trains in a
        moment (:mod:`linkkb.models.cache`)."""
        return self.models.default_name()

    def stored_models(self) -> list[str]:
        """Reasoners with a model stored in the KB folder."""
        return kbfolder.stored_models(self.path) if self.path is not None else []

    def model_status(self, name: str) -> dict | None:
        """The stored model of ``name`` in the KB folder: ``path``, ``observations``, ``trained_at``,
        ``stale`` (the observations changed since it was trained); None when there is none."""
        return self.models.status(name)

    def reasoner(self, name: str):
        """The reasoner ``name``: cached, else the model stored in the KB folder (with a
        :class:`StaleModelWarning` when the data changed since), else trained now (not stored)."""
        return self.models.get(name)

    # ---- asking ----------------------------------------------------------------------------------------
    def ask(self, known: "Mapping | Sequence | str | Query", target: "str | Sequence[str] | None" = None,
            reasoner: "str | Any | None" = None, top_k: int | None = None, write: bool = False,
            about: str | None = None, object: object = None, at: object = None) -> Distribution:
        """Answer one query: the distribution over the target role's values (or, for several targets,
        over value tuples: p(a|k) p(b|a,k) ...). ``write=True`` stores the answer as predictions about
        the observation ``about``. ``object=ID`` (and ``at=TIME``): about that known object then."""
        if object is not None or at is not None:
            return memory_of(self.facts).ask_query(known, target, object, at, memory_reasoner(self.models, reasoner))
        query = known if isinstance(known, Query) else Query.make(known, target if target is not None else ())
        if write and not about:
            raise QueryError("write=True needs about=IRI: the observation the predictions are about")
        plan = self.check_query(query)          # before a reasoner is trained for it
        model = self.models.resolve(reasoner)
        dist = self.models.answer(model, [query], top_k, [plan])[0]
        if write:
            kbpredictions.write_answer(self.facts, about, query, dist, model, self.models.hash(model))
        return dist

    def find(self, description: "Mapping | Sequence | str | Query", at: object = None,
             reasoner: "str | Any | None" = None, top_k: int | None = 10):
        """Known objects ranked by the probability that each matches ``description`` at ``at``,
        with the place to look (:mod:`linkkb.memory.finding`); pairs or words ("a clean cup")."""
        return memory_of(self.facts).find_query(description, memory_reasoner(self.models, reasoner), at, top_k)

    def ask_many(self, queries: Sequence[QueryLike], reasoner: "str | Any | None" = None,
                 top_k: int | None = None) -> list[Distribution]:
        """Answer many queries with batched predict calls (one per target of the longest chain).
        A query is a :class:`Query`, a ``(known, target)`` tuple or ``{"known": ..., "target": ...}``."""
        from linkkb.models.answer import as_query

        qs = [as_query(q) for q in iterable_arg(queries, "ask_many", "a list of queries", QueryError)]
        plans = [self.check_query(q) for q in qs]
        return self.models.answer(self.models.resolve(reasoner), qs, top_k, plans)

    # ---- write-back, object search, active perception (kb/models/infer.py, kb/models/search.py, kb/models/active.py) ----
    def infer(self, objects: Sequence[object] | None = None, roles: "str | Sequence[str] | None" = None,
              reasoner: "str | Any | None" = None, top_k: int | None = 5, batch_size: int = 512,
              progress: bool = False):
        """Answer ``roles`` for each object's current state in batches and write the answers as
        predictions with PROV-O provenance, replacing this reasoner's earlier ones for the same
        object and role; observed roles are never predicted. ``roles`` defaults to the schema's
        ``domain.infer_roles`` (lk:inferRoles). See :mod:`linkkb.models.infer`."""
        from linkkb.models.infer import infer

        return infer(self.facts, self.models, objects, roles, reasoner, top_k, batch_size, progress)

    def search(self, query: "Query | Mapping[str, Any]", reasoner: "str | Any | None" = None,
               top_k: int | None = 10, mode: str = "auto", roles: "Sequence[str] | None" = None):
        """Ranked places (the schema's search targets, e.g. room x location) for a description: the
        chain-rule joint where the reasoner's joint is exact, else the product of marginals
        (:mod:`linkkb.models.search`)."""
        from linkkb.models.search import search

        return search(self.facts, self.models, query, reasoner, top_k, mode, roles)

    def next_best_observation(self, known: "Mapping | Query", target: str, actions: Mapping[str, float],
                              reasoner: "str | Any | None" = None):
        """The sensing action (a role it reveals -> its cost) with the most expected information
        gain about ``target`` per unit cost (:mod:`linkkb.models.active`)."""
        from linkkb.models.active import next_best_observation

        return next_best_observation(self.facts, self.models, known, target, actions, reasoner)

    def current(self, object_id: object, role: str, reasoner: str | None = None):
        """An object's role as a planner should read it: observed beats predicted (:func:`linkkb.models.infer.current`)."""
        from linkkb.models.infer import current

        return current(self.facts, object_id, role, reasoner)

    def check_query(self, query: Query) -> "Plan":
        """Raise :class:`QueryError` (or an unknown-name error with suggestions) if the query cannot
        be answered under this schema; nothing is trained or asked. Returns the query's plan in value
        ids, which answering it reuses."""
        from linkkb.models.answer import plan_query

        if not isinstance(query, Query):
            raise QueryError(f"not a query: {query!r}")
        return plan_query(self.schema, query, self.facts.value_id)
