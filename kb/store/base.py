"""RDF stores behind one small interface: rdflib in memory (``memory_store``), or Oxigraph (pyoxigraph)
in memory or on disk.

The knowledge base writes N-Quads lines that it builds itself from validated IRIs (terms in
N-Triples syntax, see :func:`nt_iri` and :func:`nt_literal`) and its own algorithms read back python
values (:meth:`Store.query`): an IRI comes back as :class:`IRI` (a ``str``), a literal as ``int``,
``float``, ``bool`` or ``str``. What users query (``kb.sparql``) comes from :meth:`Store.query_terms`:
the RDF terms themselves, as pyoxigraph objects. Every write is all or nothing: Oxigraph loads a
batch in one transaction; the rdflib store undoes a batch that failed half-way. ``bulk_load`` is not
one transaction (:mod:`linkkb.io.ingest` loads only a copy nobody reads).

Choose a backend with one argument: ``open_store("oxigraph")`` (the default: measured faster and
smaller, see ``benchmarks/kb_ingest.py``), ``open_store("oxigraph", path)`` on disk, or
``open_store("memory")`` for rdflib's pure-python memory store.
"""

from __future__ import annotations

from dataclasses import dataclass

import contextlib
import io
import itertools
import uuid
from pathlib import Path
from typing import Any, BinaryIO, Callable, Iterable, Iterator, Sequence

from linkkb.ontology import DataFormatError, LinkKBError, QueryError, atomic_write
from linkkb.ontology import namespaces as ns

STORE_KINDS = ("oxigraph", "memory", "sparql")
DEFAULT_STORE = "oxigraph"
DEFAULT_GRAPH = ""      # in a query's default_graph list: the store's own default graph (never an IRI)

#: Prefixes every SPARQL query may use without declaring them.
PREFIXES = {"lk": ns.LK, "val": ns.VAL, "prov": ns.PROV, "rdf": ns.RDF, "rdfs": ns.RDFS,
            "skos": ns.SKOS, "xsd": ns.XSD}

#: Export formats: short name -> (oxigraph format attribute, rdflib format name, holds named graphs).
FORMATS = {"nq": ("N_QUADS", "nquads", True), "trig": ("TRIG", "trig", True),
           "ttl": ("TURTLE", "turtle", False), "nt": ("N_TRIPLES", "nt", False)}

_INT_TYPES = {ns.XSD + t for t in ("integer", "int", "long", "short", "byte", "nonNegativeInteger",
                                   "positiveInteger", "unsignedInt", "unsignedLong")}
_FLOAT_TYPES = {ns.XSD + t for t in ("double", "float", "decimal")}
_BOOL = ns.XSD + "boolean"


class IRI(str):
    """An IRI in a query answer (a plain ``str`` that says it is an IRI, not a string literal)."""

    __slots__ = ()

    def __repr__(self) -> str:
        return f"IRI({str.__repr__(self)})"


class SelectResult(list):
    """The rows of a SELECT answer (dicts variable -> value or term, None where unbound) and its variables."""

    def __init__(self, variables: Sequence[str], rows: Iterable[dict]) -> None:
        super().__init__(rows)
        self.variables = list(variables)

    def tuples(self) -> list[tuple]:
        """The rows as tuples in variable order."""
        return [tuple(r.get(v) for v in self.variables) for r in self]


# ---- N-Triples terms ---------------------------------------------------------------------------
_ESCAPES = str.maketrans({"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r"})


def nt_iri(iri: str) -> str:
    """An IRI as an N-Triples term."""
    return f"<{iri}>"


def nt_literal(lexical: object, datatype: str | None = None) -> str:
    """A literal as an N-Triples term (a plain string literal when ``datatype`` is None)."""
    text = f'"{str(lexical).translate(_ESCAPES)}"'
    return f"{text}^^<{datatype}>" if datatype else text


def oxigraph_value(term) -> object:
    """A pyoxigraph term as the plain value the stores return (IRI, Python literal, ``_:id``)."""
    import pyoxigraph as ox

    if isinstance(term, ox.NamedNode):
        return IRI(term.value)
    if isinstance(term, ox.Literal):
        return python_value(term.value, term.datatype.value if term.datatype else None)
    if isinstance(term, ox.BlankNode):
        return f"_:{term.value}"
    return str(term)


def python_value(lexical: str, datatype: str | None) -> object:
    """The python value of a literal: int, float, bool, else the lexical form."""
    try:
        if datatype in _INT_TYPES:
            return int(lexical)
        if datatype in _FLOAT_TYPES:
            return float(lexical)
    except ValueError:
        return lexical
    if datatype == _BOOL:
        return lexical in ("true", "1")
    return lexical


def terms_of_answer(res: Any) -> "SelectResult | bool | list":
    """A pyoxigraph answer (QuerySolutions, QueryBoolean, QueryTriples) read into a
    :class:`SelectResult` of terms (None where unbound), a bool, or a list of Triples."""
    import pyoxigraph as ox

    if isinstance(res, ox.QuerySolutions):
        names = [v.value for v in res.variables]
        return SelectResult(names, ({n: sol[n] for n in names} for sol in res))
    if isinstance(res, ox.QueryBoolean):
        return bool(res)
    return list(res)


def with_prefixes(query: str) -> str:
    """The query with PREFIX lines for the standard prefixes it uses but does not declare."""
    head = query.lower()
    missing = [f"PREFIX {k}: <{v}>" for k, v in PREFIXES.items() if f"prefix {k}:" not in head]
    return "\n".join(missing + [query])


class StoreError(LinkKBError, RuntimeError):
    """A store that cannot be opened or written."""


# ---- the interface -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Capabilities:
    """What a store can do beyond the interface; the KB asks these instead of the kind of store.

    - ``in_process``: SPARQL runs in this process (extension functions calling a reasoner inline).
    - ``lazy_answers``: :meth:`lazy_answer` gives the engine's answer, evaluated as it is read.
    - ``snapshot_reads``: a reader sees one consistent version while a writer writes, so reads need
      no lock against writes.
    - ``bulk_load``: N-Quads can be bulk loaded into a fresh store or a staged copy of an on-disk one
      (the import's fast writers and the folder's staged swap).
    - ``grouped_quads``: :meth:`Store.quads` streams one graph with each subject's quads adjacent
      (the fast read-back of :func:`linkkb.facts.dataset.read_dataset`).
    """

    in_process: bool = False
    lazy_answers: bool = False
    snapshot_reads: bool = False
    bulk_load: bool = False
    grouped_quads: bool = False


class Store:
    """What the knowledge base needs from an RDF store."""

    kind: str = ""
    capabilities: Capabilities = Capabilities()
    path: Path | None = None

    read_only: bool = False

    def add_nquads(self, lines: Iterable[str], check: Callable[[], None] | None = None) -> int:
        """Add N-Quads text in one transaction (all or nothing). Each item is one or more complete
        lines (the KB passes one block per node, generated lazily); returns how many items.
        ``check`` is called between pieces; an exception from it aborts the transaction."""
        raise NotImplementedError

    def update(self, sparql_update: str, base_iri: str | None = None) -> None:
        """Run a SPARQL 1.1 update (standard prefixes predeclared; relative IRIs resolved against
        ``base_iri``). The KB's own writes use it; changes by users go through ``KnowledgeBase.update``."""
        raise NotImplementedError

    def query_terms(self, sparql: str, functions: "dict | None" = None, default_graph: "Sequence[str] | None" = None,
                    named_graphs: "Sequence[str] | None" = None, base_iri: str | None = None):
        """Like :meth:`query`, but every value is the RDF term the store holds (a pyoxigraph
        ``NamedNode``, ``Literal`` or ``BlankNode``); CONSTRUCT/DESCRIBE give pyoxigraph ``Triple`` objects.
        ``default_graph`` / ``named_graphs`` (graph IRIs; either given: both replace the query's own
        dataset, an absent one meaning no graph; ``DEFAULT_GRAPH``: the store's own) are the SPARQL
        protocol's dataset; ``base_iri`` resolves relative IRIs."""
        raise NotImplementedError

    def lazy_answer(self, sparql: str, default_graph: "Sequence[str] | None" = None,
                    named_graphs: "Sequence[str] | None" = None, base_iri: str | None = None) -> Any:
        """The engine's own answer, evaluated as it is read (stores with ``capabilities.lazy_answers``)."""
        raise NotImplementedError

    def staged_copy(self) -> "Store":
        """An in-memory copy of every quad, on which an update can be tried before it is made here."""
        raise NotImplementedError

    def write_token(self) -> "str | None":
        """A token each write changes first, for an on-disk store (see ``OxigraphStore``); else None."""
        return None

    def default_dataset(self) -> "list[str] | None":
        """The graphs to send as the dataset of a user query that names none, for a store whose
        default graph is not the union of its graphs; None (the default) where it is."""
        return None

    def query(self, sparql: str, functions: "dict | None" = None) -> "SelectResult | bool | list[tuple]":
        """SELECT -> :class:`SelectResult`, ASK -> bool, CONSTRUCT/DESCRIBE -> list of (s, p, o).
        The default graph is the union of all graphs; standard prefixes are predeclared.
        ``functions``: extension functions (IRI -> callable over python values), for stores that run
        SPARQL in this process (see ``linkkb.sparql.functions``)."""
        raise NotImplementedError

    def triples(self, graph: str) -> Iterator[tuple[str, str, object]]:
        """Every (subject, predicate, object) of a named graph, objects as python values."""
        raise NotImplementedError

    def count(self, graph: str | None = None) -> int:
        """Quads in a graph, or in the whole store."""
        raise NotImplementedError

    def dump(self, path: "str | Path | BinaryIO", fmt: str, graphs: Sequence[str]) -> None:
        """Write ``graphs`` to a file (a path, written atomically, or an open binary file) in a
        format of :data:`FORMATS` (triple formats merge them)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the store (an on-disk store can then be opened again)."""

    def __len__(self) -> int:
        return self.count()


def output(target: "str | Path | BinaryIO") -> "contextlib.AbstractContextManager[BinaryIO]":
    """A context giving a binary file to write an export to: ``target`` itself when it is an open
    file (standard output), else a temporary file renamed over the path at the end (atomic)."""
    if hasattr(target, "write"):
        return contextlib.nullcontext(target)
    return atomic_write(target, binary=True)


def check_format(fmt: str) -> tuple[str, str, bool]:
    """The :data:`FORMATS` entry of an export format, or a clear error naming the formats."""
    if fmt not in FORMATS:
        raise DataFormatError(f"unknown RDF export format {fmt!r}; use one of {', '.join(FORMATS)}")
    return FORMATS[fmt]


# ---- Oxigraph -----------------------------------------------------------------------------------
#: A file in an on-disk store's folder that each write rewrites first (see ``write_token``).
WRITE_TOKEN = "linkkb-write-token"


class _PythonWriter:
    """A file whose ``write`` is Python code, so that a signal during a long dump is handled at the
    next buffer Oxigraph writes, not after the whole dump (its error removes the temporary file)."""

    def __init__(self, f: BinaryIO) -> None:
        self._f = f

    def write(self, data: bytes) -> int:
        return self._f.write(data)

    def flush(self) -> None:
        self._f.flush()


class _LineReader(io.RawIOBase):
    """A file-like view of an iterable of N-Quads text pieces, so a big batch streams into
    Oxigraph's parser without ever being held as one text (or one list of texts) in memory."""

    def __init__(self, pieces: Iterable[str], chunk: int = 2000, check: Callable[[], None] | None = None) -> None:
        self._pieces, self._chunk, self._check = iter(pieces), chunk, check
        self._buf, self._off, self.count = b"", 0, 0

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:  # type: ignore[override]
        if self._check is not None:
            self._check()                   # raising here aborts Oxigraph's transaction
        if self._off >= len(self._buf):
            block = list(itertools.islice(self._pieces, self._chunk))
            if not block:
                return 0
            self.count += len(block)
            self._buf, self._off = "".join(block).encode(), 0
        n = min(len(b), len(self._buf) - self._off)
        b[:n] = memoryview(self._buf)[self._off:self._off + n]
        self._off += n
        return n


#: N-Quads lines after which a write is flushed to the store's files (see ``OxigraphStore.flush``)
FLUSH_LINES = 50_000


class OxigraphStore(Store):
    """pyoxigraph.Store in memory, or on disk (RocksDB) when a path is given."""

    kind = "oxigraph"
    capabilities = Capabilities(in_process=True, lazy_answers=True, snapshot_reads=True, bulk_load=True,
                                grouped_quads=True)

    def __init__(self, path: str | Path | None = None, read_only: bool = False) -> None:
        import pyoxigraph as ox

        self._ox = ox
        self.path = Path(path) if path is not None else None
        self.read_only = read_only and path is not None
        try:
            if path is None:
                self._store = ox.Store()
            else:
                self._store = ox.Store.read_only(str(path)) if self.read_only else ox.Store(str(path))
        except OSError as e:
            raise StoreError(f"cannot open the Oxigraph store at {path}: {e} "
                             "(is another process using it?)") from None

    def add_nquads(self, lines: Iterable[str], check: Callable[[], None] | None = None) -> int:
        self._writable()
        source = _LineReader(lines, check=check)
        reader = io.BufferedReader(source, 1 << 20)
        try:
            # one transaction. lenient: skip re-validating IRIs; the KB mints them from validated,
            # percent-encoded names (about 30% faster)
            self._store.load(reader, format=self._ox.RdfFormat.N_QUADS, lenient=True)
        except SyntaxError as e:
            raise DataFormatError(f"invalid RDF built for the store: {e}") from None
        if source.count >= FLUSH_LINES:   # kill -9 from now on leaves no large log for the next open to replay
            self.flush()
        return source.count

    def _writable(self) -> None:
        if self.read_only:
            raise StoreError(f"the store at {self.path} is open read-only")
        if self.path is not None:       # before every write: the counts kept beside it are stale now
            (Path(self.path) / WRITE_TOKEN).write_text(uuid.uuid4().hex)

    def write_token(self) -> str | None:
        """A token every write changes first (None in memory): see :mod:`linkkb.facts.counts`."""
        if self.path is None:
            return None
        try:
            return (Path(self.path) / WRITE_TOKEN).read_text()
        except FileNotFoundError:
            return ""

    def update(self, sparql_update: str, base_iri: str | None = None) -> None:
        self._writable()
        try:
            self._store.update(sparql_update, prefixes=PREFIXES, base_iri=base_iri)
        except SyntaxError as e:
            raise QueryError(f"SPARQL update syntax error: {e}") from None

    def add_quads(self, quads: Iterable) -> None:
        """Add pyoxigraph ``Quad`` objects in one transaction (terms as they are, nothing re-parsed)."""
        self._writable()
        self._store.extend(quads)

    def staged_copy(self) -> "OxigraphStore":
        copy = OxigraphStore()
        copy.add_quads(self._store)
        return copy

    def _value(self, term) -> object:
        return oxigraph_value(term)

    def _term(self, value):
        ox = self._ox
        if value is None:
            return None
        if isinstance(value, IRI):
            return ox.NamedNode(value)
        if isinstance(value, bool):
            return ox.Literal(str(value).lower(), datatype=ox.NamedNode(_BOOL))
        if isinstance(value, int):
            return ox.Literal(str(value), datatype=ox.NamedNode(ns.XSD + "integer"))
        if isinstance(value, float):
            return ox.Literal(repr(value), datatype=ox.NamedNode(ns.XSD + "double"))
        return ox.Literal(str(value))

    def _run(self, sparql: str, functions, default_graph=None, named_graphs=None, base_iri=None):
        """pyoxigraph's own answer object (lazy: read it in the calling thread)."""
        ox = self._ox
        kw: dict = {"prefixes": PREFIXES, "base_iri": base_iri}
        if functions:
            kw["custom_functions"] = {
                ox.NamedNode(iri): (lambda f: lambda *args: self._term(f(*map(self._value, args))))(f)
                for iri, f in functions.items()}
        if default_graph is None and named_graphs is None:
            kw["use_default_graph_as_union"] = True
        else:
            kw["default_graph"] = [ox.NamedNode(g) if g else ox.DefaultGraph() for g in default_graph or ()]
            kw["named_graphs"] = [ox.NamedNode(g) for g in named_graphs or ()]
        try:
            return self._store.query(sparql, **kw)
        except SyntaxError as e:
            raise QueryError(f"SPARQL syntax error: {e}") from None

    def query(self, sparql: str, functions: "dict | None" = None):
        res = self._run(sparql, functions)
        ox, value = self._ox, self._value
        if isinstance(res, ox.QuerySolutions):
            names = [v.value for v in res.variables]
            return SelectResult(names, ({n: None if sol[n] is None else value(sol[n]) for n in names}
                                        for sol in res))
        if isinstance(res, ox.QueryBoolean):
            return bool(res)
        return [(value(t.subject), value(t.predicate), value(t.object)) for t in res]

    def query_terms(self, sparql: str, functions: "dict | None" = None, default_graph: Sequence[str] | None = None,
                    named_graphs: Sequence[str] | None = None, base_iri: str | None = None):
        res = self._run(sparql, functions, default_graph, named_graphs, base_iri)
        return terms_of_answer(res)

    def lazy_answer(self, sparql: str, default_graph: Sequence[str] | None = None,
                    named_graphs: Sequence[str] | None = None, base_iri: str | None = None) -> Any:
        """pyoxigraph's own answer (``QuerySolutions``, ``QueryBoolean``, ``QueryTriples``), evaluated
        as it is read: the service writes it out row by row. It must be read in the calling thread."""
        return self._run(sparql, None, default_graph, named_graphs, base_iri)

    def quads(self, graph: str) -> Iterator[Any]:
        """pyoxigraph's own quads of one graph, unconverted (the fast path of :func:`linkkb.facts.dataset.read_dataset`)."""
        return self._store.quads_for_pattern(None, None, None, self._ox.NamedNode(graph))

    def triples(self, graph: str) -> Iterator[tuple[str, str, object]]:
        value = self._value
        for q in self._store.quads_for_pattern(None, None, None, self._ox.NamedNode(graph)):
            yield q.subject.value, q.predicate.value, value(q.object)

    def count(self, graph: str | None = None) -> int:
        if graph is None:
            return len(self._store)
        res = self._store.query(f"SELECT (COUNT(*) AS ?n) WHERE {{ GRAPH <{graph}> {{ ?s ?p ?o }} }}")
        return int(next(iter(res))["n"].value)

    def dump(self, path: str | Path, fmt: str, graphs: Sequence[str]) -> None:
        attr, _, quads = check_format(fmt)
        ox = self._ox
        rdf_format = getattr(ox.RdfFormat, attr)
        prefixes = {"lk": ns.LK, "prov": ns.PROV, "xsd": ns.XSD, "rdf": ns.RDF, "rdfs": ns.RDFS}
        with output(path) as f:         # temp file + rename: never half-written
            out = _PythonWriter(f)      # Python runs at each write: Ctrl-C / SIGTERM act at once
            if quads:
                chosen = [ox.NamedNode(g) for g in graphs]
                temp = ox.Store()
                for g in chosen:
                    found = self._store.quads_for_pattern(None, None, None, g)
                    for batch in iter(lambda: list(itertools.islice(found, 20_000)), []):
                        temp.extend(batch)      # in batches, for the same reason
                temp.dump(out, format=rdf_format, **({"prefixes": prefixes} if fmt == "trig" else {}))
            else:
                for g in graphs:
                    kw = {"prefixes": prefixes} if fmt == "ttl" else {}
                    self._store.dump(out, format=rdf_format, from_graph=ox.NamedNode(g), **kw)

    def bulk_load(self, pieces: Iterable[str], check: Callable[[], None] | None = None) -> int:
        """Add N-Quads with Oxigraph's bulk loader (as :meth:`add_nquads`): fast, bounded memory, NOT
        one transaction, so :mod:`linkkb.io.ingest` loads only stores nobody reads yet."""
        self._writable()
        source = _LineReader(pieces, check=check)
        try:
            self._store.bulk_load(io.BufferedReader(source, 1 << 20), format=self._ox.RdfFormat.N_QUADS, lenient=True)
        except SyntaxError as e:
            raise DataFormatError(f"invalid RDF built for the store: {e}") from None
        return source.count

    def backup(self, target: str | Path) -> None:
        """A consistent copy of this on-disk store at ``target`` (hard links: cheap at any size)."""
        self._store.backup(str(target))

    def reopen(self, wait: float = 30.0) -> None:
        """Open what is at the path now (after a swap of folders; closed before it); waits up to
        ``wait`` s for queries of other threads that still hold the old store."""
        import time

        deadline = time.monotonic() + wait
        while True:
            try:
                self._store = (self._ox.Store.read_only if self.read_only else self._ox.Store)(str(self.path))
                return
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def flush(self) -> None:
        """Write memory buffers to files: the next open (a reader cannot flush) replays no log.

        Called after large writes only (``FLUSH_LINES``) and at close: a flush starts the store
        engine's background work, and a worker process forked while that work holds its locks (the
        service's stoppable queries) would wait for it forever. A small write leaves a small log,
        cheap to replay."""
        if self.path is not None and not self.read_only and self._store is not None:
            self._store.flush()

    def close(self) -> None:
        if getattr(self, "_store", None) is not None:
            if not self.read_only:
                self.flush()
            self._store = None
