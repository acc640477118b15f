"""SPARQL answers as RDF terms, as lossless Python values, and in every standard format.

``kb.sparql`` answers with the terms the store holds (pyoxigraph ``NamedNode``, ``Literal``,
``BlankNode``), or with plain Python values (the default) through :func:`python_value`, which is
lossless: every IRI, blank node, datatype and language tag comes back, and :func:`term_of` turns a
value into the same term again (numbers and dates up to their canonical lexical form):

=====================================  ==============================================================
term                                   Python value
=====================================  ==============================================================
IRI                                    :class:`linkkb.store.base.IRI` (a ``str``)
blank node                             :class:`BNode` (a ``str``: the label, without ``_:``)
``"chat"@fr``                          :class:`LangString` (a ``str`` with ``.lang``)
xsd:string                             ``str``
xsd:integer / double / decimal         ``int`` / ``float`` / ``decimal.Decimal``
xsd:boolean                            ``bool``
xsd:date / xsd:dateTime                ``datetime.date`` / ``datetime.datetime``
any other datatype, or a lexical form  :class:`TypedLiteral` (a ``str`` with ``.datatype``)
that does not parse
=====================================  ==============================================================

Serializing never writes RDF or SPARQL results by hand: :func:`serialize` hands terms to
pyoxigraph's own writers (``QueryResultsFormat`` for solutions and booleans, ``RdfFormat`` for graphs).
pyoxigraph cannot build a ``QuerySolutions`` from Python rows, so solutions from any store are put
in a scratch in-memory store (one node per row, one quad per bound variable) and read back with a
``SELECT`` whose solutions pyoxigraph then writes.
"""

from __future__ import annotations

import datetime as _dt
import math
from decimal import Decimal, InvalidOperation
from typing import Any

from linkkb.ontology import DataFormatError
from linkkb.ontology import namespaces as ns

from linkkb.store.base import IRI, SelectResult

XSD = ns.XSD
_ROW = "urn:linkkb:scratch:row"
_VAR = "urn:linkkb:scratch:var:"
_INDEX = "urn:linkkb:scratch:index"

#: Result formats for SELECT / ASK: short name -> pyoxigraph QueryResultsFormat attribute.
RESULT_FORMATS = {"json": "JSON", "xml": "XML", "csv": "CSV", "tsv": "TSV"}
#: Graph formats for CONSTRUCT / DESCRIBE: short name -> pyoxigraph RdfFormat attribute.
GRAPH_FORMATS = {"ttl": "TURTLE", "nt": "N_TRIPLES", "nq": "N_QUADS", "trig": "TRIG", "rdfxml": "RDF_XML",
                 "jsonld": "JSON_LD"}


class BNode(str):
    """A blank node in a Python-valued answer: its label, without ``_:``."""

    __slots__ = ()

    def __repr__(self) -> str:
        return f"BNode({str.__repr__(self)})"


class Annotated(str):
    """A string with one annotation, the attribute named by ``annotation`` (pickles with it)."""

    annotation = ""

    def __new__(cls, text: str, value: str) -> "Annotated":
        obj = super().__new__(cls, text)
        setattr(obj, cls.annotation, value)
        return obj

    def __getnewargs__(self) -> tuple[str, str]:
        return str(self), getattr(self, self.annotation)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str.__repr__(self)}, {self.annotation}={getattr(self, self.annotation)!r})"


class LangString(Annotated):
    """A language-tagged string: the text, and its tag in ``.lang``."""

    annotation = "lang"
    lang: str


class TypedLiteral(Annotated):
    """A literal kept as its lexical form with its datatype IRI in ``.datatype``."""

    annotation = "datatype"
    datatype: str


def _datetime(text: str) -> _dt.datetime:
    return _dt.datetime.fromisoformat(text[:-1] + "+00:00" if text.endswith("Z") else text)


_PARSERS = {XSD + "integer": int, XSD + "double": float, XSD + "decimal": Decimal,
            XSD + "date": _dt.date.fromisoformat, XSD + "dateTime": _datetime}


def python_value(term: Any) -> object:
    """The lossless Python value of a pyoxigraph term (see the module docstring); None stays None."""
    import pyoxigraph as ox

    if term is None:
        return None
    if isinstance(term, ox.NamedNode):
        return IRI(term.value)
    if isinstance(term, ox.BlankNode):
        return BNode(term.value)
    if not isinstance(term, ox.Literal):
        return term                                    # an RDF-star triple term stays a term
    if term.language:
        return LangString(term.value, term.language)
    datatype = term.datatype.value
    if datatype == XSD + "string":
        return term.value
    if datatype == XSD + "boolean" and term.value in ("true", "false"):
        return term.value == "true"
    parse = _PARSERS.get(datatype)
    if parse is not None:
        try:
            value = parse(term.value)
        except (ValueError, InvalidOperation):
            return TypedLiteral(term.value, datatype)
        if not isinstance(value, float) or math.isfinite(value):   # NaN and INF keep their lexical form
            return value
    return TypedLiteral(term.value, datatype)


def term_of(value: Any) -> Any:
    """The pyoxigraph term of a value :func:`python_value` returns (its inverse)."""
    import pyoxigraph as ox

    if value is None or isinstance(value, (ox.NamedNode, ox.BlankNode, ox.Literal, ox.Triple)):
        return value

    def typed(lexical: str, datatype: str):
        return ox.Literal(lexical, datatype=ox.NamedNode(datatype))

    if isinstance(value, IRI):
        return ox.NamedNode(value)
    if isinstance(value, BNode):
        return ox.BlankNode(value)
    if isinstance(value, LangString):
        return ox.Literal(str(value), language=value.lang)
    if isinstance(value, TypedLiteral):
        return typed(str(value), value.datatype)
    if isinstance(value, bool):
        return typed("true" if value else "false", XSD + "boolean")
    if isinstance(value, int):
        return typed(str(value), XSD + "integer")
    if isinstance(value, float):
        text = repr(value) if math.isfinite(value) else "NaN" if value != value else "INF" if value > 0 else "-INF"
        return typed(text, XSD + "double")
    if isinstance(value, Decimal):
        return typed(str(value), XSD + "decimal")
    if isinstance(value, _dt.datetime):
        return typed(value.isoformat(), XSD + "dateTime")
    if isinstance(value, _dt.date):
        return typed(value.isoformat(), XSD + "date")
    return ox.Literal(str(value))


def as_python(result: Any) -> Any:
    """A term-valued answer (SelectResult, bool, list of triples) with every term as its Python value."""
    if isinstance(result, bool):
        return result
    if isinstance(result, SelectResult):
        return SelectResult(result.variables, ({v: python_value(row.get(v)) for v in result.variables}
                                                for row in result))
    return [(python_value(t.subject), python_value(t.predicate), python_value(t.object)) for t in result]


def format_names(result: Any) -> dict[str, str]:
    """The formats an answer can be written in: short name -> media type (solutions and booleans:
    :data:`RESULT_FORMATS`; graphs: :data:`GRAPH_FORMATS`)."""
    import pyoxigraph as ox

    if isinstance(result, (bool, SelectResult)):
        return {k: getattr(ox.QueryResultsFormat, a).media_type for k, a in RESULT_FORMATS.items()}
    return {k: getattr(ox.RdfFormat, a).media_type for k, a in GRAPH_FORMATS.items()}


def serialize(result: Any, fmt: str) -> bytes:
    """An answer of ``kb.sparql(..., terms=True)`` written by pyoxigraph in format ``fmt`` (a key of
    :data:`RESULT_FORMATS` for solutions and booleans, of :data:`GRAPH_FORMATS` for graphs)."""
    import pyoxigraph as ox

    if isinstance(result, (bool, SelectResult)):
        if fmt not in RESULT_FORMATS:
            raise DataFormatError(f"a SELECT or ASK answer cannot be written as {fmt!r}; use one of "
                                  f"{', '.join(RESULT_FORMATS)}")
        qformat = getattr(ox.QueryResultsFormat, RESULT_FORMATS[fmt])
        return _as_query_results(result).serialize(format=qformat)
    if fmt not in GRAPH_FORMATS:
        raise DataFormatError(f"a CONSTRUCT or DESCRIBE answer cannot be written as {fmt!r}; use one of "
                              f"{', '.join(GRAPH_FORMATS)}")
    rformat = getattr(ox.RdfFormat, GRAPH_FORMATS[fmt])
    triples = [t if isinstance(t, ox.Triple) else ox.Triple(*map(term_of, t)) for t in result]
    if rformat.supports_datasets:
        triples = [ox.Quad(t.subject, t.predicate, t.object, ox.DefaultGraph()) for t in triples]
    kw = {"prefixes": prefixes()} if fmt in ("ttl", "trig") else {}
    return ox.serialize(triples, format=rformat, **kw)


def prefixes() -> dict[str, str]:
    """The prefixes graphs are written with (Turtle, TriG)."""
    return {"lk": ns.LK, "val": ns.VAL, "prov": ns.PROV, "rdf": ns.RDF, "rdfs": ns.RDFS, "xsd": ns.XSD}


def _as_query_results(result: "bool | SelectResult"):
    """A pyoxigraph QueryBoolean / QuerySolutions holding ``result`` (see the module docstring)."""
    import pyoxigraph as ox

    scratch = ox.Store()
    if isinstance(result, bool):
        return scratch.query("ASK {}" if result else "ASK { FILTER(false) }")
    index, quads = ox.NamedNode(_INDEX), []
    variables = [ox.NamedNode(_VAR + v) for v in result.variables]
    for i, row in enumerate(result):
        node = ox.NamedNode(f"{_ROW}{i}")
        quads.append(ox.Quad(node, index, ox.Literal(str(i), datatype=ox.NamedNode(XSD + "integer"))))
        for v, p in zip(result.variables, variables):
            t = row.get(v)
            if t is not None:
                quads.append(ox.Quad(node, p, term_of(t)))
    scratch.extend(quads)
    if not result.variables:                            # SELECT with no variable: n empty rows
        return scratch.query("SELECT * WHERE { VALUES () { " + "() " * len(result) + "} }")
    names = " ".join(f"?{v}" for v in result.variables)
    optional = " ".join(f"OPTIONAL {{ ?row <{_VAR}{v}> ?{v} }}" for v in result.variables)
    return scratch.query(f"SELECT {names} WHERE {{ ?row <{_INDEX}> ?i {optional} }} ORDER BY ?i")
