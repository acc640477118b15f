"""rdflib's pure-python in-memory ``Dataset`` behind the :class:`linkkb.store.base.Store` interface
(``open_store("memory")``): about 1 KB per triple, for small KBs and for checking the Oxigraph store."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

from linkkb.ontology import DataFormatError, QueryError

from linkkb.store.base import IRI, PREFIXES, Capabilities, SelectResult, Store, check_format, output, python_value, with_prefixes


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



class MemoryStore(Store):
    """rdflib's in-memory ``Dataset`` (pure python; about 1 KB per triple)."""

    kind = "memory"
    capabilities = Capabilities(in_process=True)

    def __init__(self, quads: "Iterable[tuple] | None" = None) -> None:
        """An empty store, or one holding ``quads`` (rdflib terms: s, p, o, graph)."""
        import rdflib

        self._rdflib = rdflib
        self._ds = rdflib.Dataset(default_union=True)
        self._iris: dict[str, object] = {}
        for quad in quads or ():
            self._ds.add(quad)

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

    def update(self, sparql_update: str, base_iri: str | None = None) -> None:
        with warnings.catch_warnings():      # rdflib warns about its own deprecated internals
            warnings.simplefilter("ignore", DeprecationWarning)
            try:
                text = f"BASE <{base_iri}>\n{sparql_update}" if base_iri else sparql_update
                self._ds.update(with_prefixes(text))
            except Exception as e:  # pyparsing raises its own exception types
                if type(e).__name__ in ("ParseException", "ParseSyntaxException"):
                    raise QueryError(f"SPARQL update syntax error: {e}") from None
                raise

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
        return None if value is None else rdflib.URIRef(value) if isinstance(value, IRI) else rdflib.Literal(value)

    def _answer(self, sparql: str, functions, base_iri: str | None = None):
        """rdflib's answer object, with ``functions`` registered while the query runs."""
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
                res = self._ds.query(with_prefixes(sparql), base=base_iri)
                if res.type == "SELECT":       # evaluated here, while the functions are registered
                    res = (res.type, [str(v) for v in res.vars], list(res))
                elif res.type == "ASK":
                    res = (res.type, None, bool(res.askAnswer))
                else:
                    res = (res.type, None, list(res.graph))
            except Exception as e:  # pyparsing raises its own exception types
                if type(e).__name__ in ("ParseException", "ParseSyntaxException"):
                    raise QueryError(f"SPARQL syntax error: {e}") from None
                raise
        return res

    def query(self, sparql: str, functions: "dict | None" = None):
        kind, names, body = self._answer(sparql, functions)
        if kind == "SELECT":
            return SelectResult(names, [{n: self._value(row[i]) for i, n in enumerate(names)} for row in body])
        if kind == "ASK":
            return body
        return [(self._value(s), self._value(p), self._value(o)) for s, p, o in body]

    def query_terms(self, sparql: str, functions: "dict | None" = None, default_graph: Sequence[str] | None = None,
                    named_graphs: Sequence[str] | None = None, base_iri: str | None = None):
        if default_graph is not None or named_graphs is not None:
            raise QueryError("the rdflib 'memory' store does not take a protocol dataset (default-graph-uri, "
                             "named-graph-uri); use FROM / FROM NAMED in the query, or the oxigraph store")
        kind, names, body = self._answer(sparql, functions, base_iri)
        term = self._ox_term
        if kind == "SELECT":
            return SelectResult(names, [{n: None if row[i] is None else term(row[i]) for i, n in enumerate(names)}
                                        for row in body])
        if kind == "ASK":
            return body
        import pyoxigraph as ox

        return [ox.Triple(term(s), term(p), term(o)) for s, p, o in body]

    def _ox_term(self, term):
        """The pyoxigraph term of an rdflib term (the same IRI, blank node label, lexical form,
        datatype and language tag)."""
        import pyoxigraph as ox

        rdflib = self._rdflib
        if isinstance(term, rdflib.URIRef):
            return ox.NamedNode(str(term))
        if isinstance(term, rdflib.BNode):
            return ox.BlankNode(str(term))
        if term.language:
            return ox.Literal(str(term), language=term.language)
        return ox.Literal(str(term), datatype=ox.NamedNode(str(term.datatype)) if term.datatype else None)

    def staged_copy(self) -> "MemoryStore":
        """A copy in memory to try an update on (:mod:`linkkb.sparql.update`)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            return MemoryStore(list(self._ds.quads((None, None, None, None))))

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
        _, rdflib_format, quads = check_format(fmt)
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
            with output(path) as f:
                out.serialize(destination=f, format=rdflib_format, encoding="utf-8")
