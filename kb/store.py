"""RDF stores behind one small interface: rdflib in memory, or Oxigraph (pyoxigraph) in memory or on disk.

The knowledge base writes N-Quads lines it builds itself (:func:`nt_iri`, :func:`nt_literal`) and reads
back python values (an IRI as :class:`IRI`, a ``str``; literals as int, float, bool or str). ``add_nquads``
is all or nothing (one Oxigraph transaction; rdflib undoes); Oxigraph's ``bulk_load`` is not (see
:mod:`linkkb.ingest`). Choose a backend with ``open_store`` (:mod:`linkkb.stores`): ``"oxigraph"`` (the
default, measured faster and smaller in ``benchmarks/kb_ingest.py``), with a path on disk, or ``"memory"``.
"""

from __future__ import annotations

import io
import itertools
import warnings
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

from linkkb.ontology import DataFormatError, LinkKBError, QueryError, atomic_write
from linkkb.ontology import namespaces as ns

STORE_KINDS = ("oxigraph", "memory", "sparql")
DEFAULT_STORE = "oxigraph"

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
    """The rows of a SELECT answer (dicts of python values, None where unbound) and its variables."""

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


def _unescape(text: str) -> str:
    if "\\" not in text:
        return text
    out, i = [], 0
    while i < len(text):
        c = text[i]
        if c == "\\" and i + 1 < len(text):
            out.append({"n": "\n", "r": "\r", '"': '"', "\\": "\\"}.get(text[i + 1], text[i + 1]))
            i += 2
        else:
            out.append(c)
            i += 1
    return "".join(out)


def split_nquad(line: str) -> tuple[str, str, str, str]:
    """(subject, predicate, object, graph) terms of an N-Quads line written by this package."""
    body = line.rstrip()
    if not body.endswith(" ."):
        raise DataFormatError(f"not an N-Quads line: {line!r}")
    s, p, rest = body[:-2].split(" ", 2)
    o, g = rest.rsplit(" ", 1)
    return s, p, o, g


def with_prefixes(query: str) -> str:
    """The query with PREFIX lines for the standard prefixes it uses but does not declare."""
    head = query.lower()
    missing = [f"PREFIX {k}: <{v}>" for k, v in PREFIXES.items() if f"prefix {k}:" not in head]
    return "\n".join(missing + [query])


class StoreError(LinkKBError, RuntimeError):
    """A store that cannot be opened or written."""


# ---- the interface -----------------------------------------------------------------------------
class Store:
    """What the knowledge base needs from an RDF store."""

    kind: str = ""
    path: Path | None = None

    read_only: bool = False

    def add_nquads(self, lines: Iterable[str], check: Callable[[], None] | None = None) -> int:
        """Add N-Quads text in one transaction (all or nothing). Each item is one or more complete
        lines (the KB passes one block per node, generated lazily); returns how many items.
        ``check`` is called between pieces; an exception from it aborts the transaction."""
        raise NotImplementedError

    def update(self, sparql_update: str) -> None:
        """Run a SPARQL 1.1 update (standard prefixes predeclared)."""
        raise NotImplementedError

    def query(self, sparql: str, functions: "dict | None" = None) -> "SelectResult | bool | list[tuple]":
        """SELECT -> :class:`SelectResult`, ASK -> bool, CONSTRUCT/DESCRIBE -> list of (s, p, o).
        The default graph is the union of all graphs; standard prefixes are predeclared.
        ``functions``: extension functions (IRI -> callable over python values), for stores that run
        SPARQL in this process (see ``linkkb.sparql_functions``)."""
        raise NotImplementedError

    def triples(self, graph: str) -> Iterator[tuple[str, str, object]]:
        """Every (subject, predicate, object) of a named graph, objects as python values."""
        raise NotImplementedError

    def count(self, graph: str | None = None) -> int:
        """Quads in a graph, or in the whole store."""
        raise NotImplementedError

    def dump(self, path: str | Path, fmt: str, graphs: Sequence[str]) -> None:
        """Write ``graphs`` to a file in a format of :data:`FORMATS` (triple formats merge them)."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the store (an on-disk store can then be opened again)."""

    def __len__(self) -> int:
        return self.count()


def _check_format(fmt: str) -> tuple[str, str, bool]:
    if fmt not in FORMATS:
        raise DataFormatError(f"unknown RDF export format {fmt!r}; use one of {', '.join(FORMATS)}")
    return FORMATS[fmt]


# ---- Oxigraph -----------------------------------------------------------------------------------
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


class OxigraphStore(Store):
    """pyoxigraph.Store in memory, or on disk (RocksDB) when a path is given."""

    kind = "oxigraph"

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
        self.flush()                # kill -9 from now on leaves no log for the next open to replay
        return source.count

    def _writable(self) -> None:
        if self.read_only:
            raise StoreError(f"the store at {self.path} is open read-only")

    def update(self, sparql_update: str) -> None:
        self._writable()
        self._store.update(sparql_update, prefixes=PREFIXES)
        self.flush()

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

    def query(self, sparql: str, functions: "dict | None" = None):
        custom = None
        if functions:
            custom = {self._ox.NamedNode(iri): (lambda f: lambda *args: self._term(f(*map(self._value, args))))(f)
                      for iri, f in functions.items()}
        try:
            res = self._store.query(sparql, prefixes=PREFIXES, use_default_graph_as_union=True,
                                    **({"custom_functions": custom} if custom else {}))
        except SyntaxError as e:
            raise QueryError(f"SPARQL syntax error: {e}") from None
        ox = self._ox
        if isinstance(res, ox.QuerySolutions):
            names = [v.value for v in res.variables]
            rows = []
            for sol in res:
                row = {}
                for n in names:
                    t = sol[n]
                    row[n] = None if t is None else self._value(t)
                rows.append(row)
            return SelectResult(names, rows)
        if isinstance(res, ox.QueryBoolean):
            return bool(res)
        return [(self._value(t.subject), self._value(t.predicate), self._value(t.object)) for t in res]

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
        attr, _, quads = _check_format(fmt)
        ox = self._ox
        rdf_format = getattr(ox.RdfFormat, attr)
        prefixes = {"lk": ns.LK, "prov": ns.PROV, "xsd": ns.XSD, "rdf": ns.RDF, "rdfs": ns.RDFS}
        with atomic_write(path, binary=True) as f:         # temp file + rename: never half-written
            if quads:
                chosen = [ox.NamedNode(g) for g in graphs]
                temp = ox.Store()
                for g in chosen:
                    temp.extend(self._store.quads_for_pattern(None, None, None, g))
                temp.dump(f, format=rdf_format, **({"prefixes": prefixes} if fmt == "trig" else {}))
            else:
                for g in graphs:
                    kw = {"prefixes": prefixes} if fmt == "ttl" else {}
                    self._store.dump(f, format=rdf_format, from_graph=ox.NamedNode(g), **kw)

    def bulk_load(self, pieces: Iterable[str], check: Callable[[], None] | None = None) -> int:
        """Add N-Quads with Oxigraph's bulk loader (as :meth:`add_nquads`): fast, bounded memory, NOT
        one transaction, so :mod:`linkkb.ingest` loads only stores nobody reads yet."""
        self._writable()
        source = _LineReader(pieces, check=check)
        try:
            self._store.bulk_load(io.BufferedReader(source, 1 << 20), format=self._ox.RdfFormat.N_QUADS, lenient=True)
        except SyntaxError as e:
            raise DataFormatError(f"invalid RDF built for the store: {e}") from None
        return source.count

    def take(self, other: "OxigraphStore") -> None:
        """Hold ``other``'s contents from now on (an in-memory swap; ``other`` is emptied)."""
        self._store, other._store = other._store, None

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
        """Write memory buffers to files: the next open (a reader cannot flush) replays no log."""
        if self.path is not None and not self.read_only and self._store is not None:
            self._store.flush()

    def close(self) -> None:
        if getattr(self, "_store", None) is not None:
            if not self.read_only:
                self.flush()
            self._store = None


# ---- rdflib -------------------------------------------------------------------------------------
class MemoryStore(Store):
    """rdflib's in-memory ``Dataset`` (pure python; about 1 KB per triple)."""

    kind = "memory"

    def __init__(self) -> None:
        import rdflib

        self._rdflib = rdflib
        self._ds = rdflib.Dataset(default_union=True)
        self._iris: dict[str, object] = {}

    def _term(self, text: str):
        rdflib = self._rdflib
        if text.startswith("<"):
            node = self._iris.get(text)
            if node is None:
                node = self._iris[text] = rdflib.URIRef(text[1:-1])
            return node
        if text.startswith('"'):
            end = text.rfind('"')
            lexical, tail = _unescape(text[1:end]), text[end + 1:]
            if tail.startswith("^^<"):
                return rdflib.Literal(lexical, datatype=rdflib.URIRef(tail[3:-1]), normalize=False)
            if tail.startswith("@"):
                return rdflib.Literal(lexical, lang=tail[1:])
            return rdflib.Literal(lexical)
        raise DataFormatError(f"unsupported RDF term {text!r}")

    def add_nquads(self, lines: Iterable[str], check: Callable[[], None] | None = None) -> int:
        quads, count = [], 0
        for block in lines:
            count += 1                     # build every term first: nothing written on error
            if check is not None and count % 1000 == 0:
                check()
            for line in block.splitlines():
                s, p, o, g = split_nquad(line)
                quads.append((self._term(s), self._term(p), self._term(o), self._term(g)))
        store = self._ds.store
        graphs = {}
        added = []
        try:
            for s, p, o, g in quads:
                ctx = graphs.get(g)
                if ctx is None:
                    ctx = graphs[g] = self._ds.graph(g)
                if (s, p, o) not in ctx:
                    store.add((s, p, o), ctx)
                    added.append((s, p, o, ctx))
        except BaseException:                   # undo: the store is as it was before
            for s, p, o, ctx in added:
                store.remove((s, p, o), ctx)
            raise
        return count

    def update(self, sparql_update: str) -> None:
        with warnings.catch_warnings():      # rdflib warns about its own deprecated internals
            warnings.simplefilter("ignore", DeprecationWarning)
            self._ds.update(with_prefixes(sparql_update))

    def _value(self, term) -> object:
        rdflib = self._rdflib
        if isinstance(term, rdflib.URIRef):
            return IRI(str(term))
        if isinstance(term, rdflib.Literal):
            return python_value(str(term), str(term.datatype) if term.datatype else None)
        if isinstance(term, rdflib.BNode):
            return f"_:{term}"
        return None if term is None else str(term)

    def _rdf_term(self, value):
        rdflib = self._rdflib
        if value is None:
            return None
        if isinstance(value, IRI):
            return rdflib.URIRef(value)
        return rdflib.Literal(value)

    def query(self, sparql: str, functions: "dict | None" = None):
        from contextlib import ExitStack

        with warnings.catch_warnings(), ExitStack() as stack:   # rdflib warns about its own deprecated internals
            warnings.simplefilter("ignore", DeprecationWarning)
            if functions:
                from rdflib.plugins.sparql.operators import register_custom_function, unregister_custom_function

                for iri, f in functions.items():
                    fn = (lambda f: lambda *args: self._rdf_term(f(*map(self._value, args))))(f)
                    register_custom_function(self._rdflib.URIRef(iri), fn, override=True)
                    stack.callback(unregister_custom_function, self._rdflib.URIRef(iri), fn)
            try:
                res = self._ds.query(with_prefixes(sparql))
            except Exception as e:  # pyparsing raises its own exception types
                if type(e).__name__ in ("ParseException", "ParseSyntaxException"):
                    raise QueryError(f"SPARQL syntax error: {e}") from None
                raise
            if res.type == "SELECT":
                names = [str(v) for v in res.vars]
                rows = [{n: self._value(row[i]) for i, n in enumerate(names)} for row in res]
                return SelectResult(names, rows)
            if res.type == "ASK":
                return bool(res.askAnswer)
            return [(self._value(s), self._value(p), self._value(o)) for s, p, o in res.graph]

    def triples(self, graph: str) -> Iterator[tuple[str, str, object]]:
        value = self._value
        for s, p, o in self._ds.graph(self._rdflib.URIRef(graph)).triples((None, None, None)):
            yield str(s), str(p), value(o)

    def count(self, graph: str | None = None) -> int:
        if graph is None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                return sum(len(g) for g in self._ds.graphs())
        return len(self._ds.graph(self._rdflib.URIRef(graph)))

    def dump(self, path: str | Path, fmt: str, graphs: Sequence[str]) -> None:
        _, rdflib_format, quads = _check_format(fmt)
        rdflib = self._rdflib
        if quads:
            out = rdflib.Dataset()
            for g in graphs:
                target = out.graph(rdflib.URIRef(g))
                for t in self._ds.graph(rdflib.URIRef(g)):
                    target.add(t)
        else:
            out = rdflib.Graph()
            for g in graphs:
                for t in self._ds.graph(rdflib.URIRef(g)):
                    out.add(t)
        for k, v in PREFIXES.items():
            out.bind(k, v)
        with warnings.catch_warnings():      # rdflib warns about its own deprecated internals
            warnings.simplefilter("ignore", DeprecationWarning)
            with atomic_write(path, binary=True) as f:
                out.serialize(destination=f, format=rdflib_format, encoding="utf-8")
