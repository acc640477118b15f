"""The Oxigraph store (pyoxigraph), in memory or on disk (RocksDB): the default backend.

Writes are N-Quads text streamed into Oxigraph's parser in one transaction (``add_nquads``), or
bulk-loaded into a copy nobody reads yet (``bulk_load``); answers come back as python values
(``query``) or as pyoxigraph's own terms (``query_terms``, ``lazy_answer``). An on-disk store keeps a
write token that each write rewrites first, so a reader can tell that the files changed under it.
"""

from __future__ import annotations

import io
import itertools
import uuid
from pathlib import Path
from typing import Any, BinaryIO, Callable, Iterable, Iterator, Sequence

from linkkb.ontology import DataFormatError, QueryError
from linkkb.ontology import namespaces as ns
from linkkb.store.base import (PREFIXES, IRI, Capabilities, SelectResult, Store, StoreError, check_format,
                               output, oxigraph_value, terms_of_answer)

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
            return ox.Literal(str(value).lower(), datatype=ox.NamedNode(ns.XSD + "boolean"))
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
