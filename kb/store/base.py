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
from pathlib import Path
from typing import Any, BinaryIO, Callable, Iterable, Iterator, Sequence

from linkkb.ontology import DataFormatError, LinkKBError, atomic_write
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
