"""``kb.sparql`` gives back the terms the store holds, on every store kind: language tags,
datatypes (xsd:date, xsd:dateTime, xsd:decimal), blank nodes and IRIs, as pyoxigraph terms
(``terms=True``) or as lossless Python values (the default), and pyoxigraph writes them in every format."""

from __future__ import annotations

import datetime as dt
import subprocess
import sys
from decimal import Decimal

import pyoxigraph as ox
import pytest

from linkkb.ontology import DataFormatError
from linkkb.ontology import namespaces as ns
from linkkb.sparql.results import (GRAPH_FORMATS, RESULT_FORMATS, BNode, LangString, TypedLiteral, python_value,
                                   serialize, term_of)
from linkkb.store.base import IRI

XSD = ns.XSD
BINDS = ('SELECT ?lang ?dec ?date ?when ?iri ?int ?dbl ?yes ?year ?unbound WHERE { BIND("chat"@fr AS ?lang) '
         'BIND("1.50"^^xsd:decimal AS ?dec) BIND("2020-01-01"^^xsd:date AS ?date) '
         'BIND("2020-01-01T10:00:00Z"^^xsd:dateTime AS ?when) BIND(<http://example.org/x> AS ?iri) '
         'BIND(7 AS ?int) BIND(1.5e0 AS ?dbl) BIND(true AS ?yes) BIND("2020"^^xsd:gYear AS ?year) }')


def test_select_terms_are_the_stored_terms(kb):
    row = kb.sparql(BINDS, terms=True)[0]
    assert row["lang"] == ox.Literal("chat", language="fr")
    assert row["dec"].datatype == ox.NamedNode(XSD + "decimal") and Decimal(row["dec"].value) == Decimal("1.5")
    assert row["date"] == ox.Literal("2020-01-01", datatype=ox.NamedNode(XSD + "date"))
    assert row["when"].datatype == ox.NamedNode(XSD + "dateTime")
    assert row["iri"] == ox.NamedNode("http://example.org/x") and row["unbound"] is None


def test_python_values_are_lossless(kb):
    row = kb.sparql(BINDS)[0]
    assert row["lang"] == "chat" and isinstance(row["lang"], LangString) and row["lang"].lang == "fr"
    assert row["dec"] == Decimal("1.5") and isinstance(row["dec"], Decimal)
    assert row["date"] == dt.date(2020, 1, 1) and not isinstance(row["date"], dt.datetime)
    assert row["when"] == dt.datetime(2020, 1, 1, 10, tzinfo=dt.timezone.utc)
    assert row["iri"] == IRI("http://example.org/x") and isinstance(row["iri"], IRI)
    assert (row["int"], row["dbl"], row["yes"]) == (7, 1.5, True) and type(row["int"]) is int
    assert isinstance(row["year"], TypedLiteral) and row["year"].datatype == XSD + "gYear"
    terms = kb.sparql(BINDS, terms=True)[0]
    for name, value in row.items():                    # each value turns back into the same term
        if value is not None:
            assert python_value(term_of(value)) == value and type(python_value(term_of(value))) is type(value)
            assert term_of(value).datatype == terms[name].datatype if hasattr(terms[name], "datatype") else True


def test_the_kbs_own_times_keep_their_datatype(kb):
    row = kb.sparql("SELECT ?t WHERE { ?s a lk:Observation ; prov:generatedAtTime ?t } LIMIT 1")[0]
    assert isinstance(row["t"], dt.datetime) and row["t"].tzinfo is not None


def test_blank_nodes_and_construct_keep_their_terms(kb):
    rows = kb.sparql("SELECT ?b WHERE { BIND(BNODE() AS ?b) }")
    assert isinstance(rows[0]["b"], BNode)
    graph = kb.sparql('CONSTRUCT { <urn:a> <urn:b> "chat"@fr . <urn:a> <urn:c> "1.50"^^xsd:decimal } WHERE {}',
                      terms=True)
    assert {t.object for t in graph} >= {ox.Literal("chat", language="fr")}
    plain = kb.sparql('CONSTRUCT { <urn:a> <urn:b> "chat"@fr } WHERE {}')
    assert plain == [(IRI("urn:a"), IRI("urn:b"), LangString("chat", "fr"))] and plain[0][2].lang == "fr"


@pytest.mark.parametrize("fmt", list(RESULT_FORMATS))
def test_results_round_trip_through_pyoxigraphs_writers(fmt):
    from linkkb import KnowledgeBase

    answer = KnowledgeBase("link").sparql(BINDS, terms=True)
    if fmt == "csv":                                   # CSV keeps lexical forms only, by its definition
        lines = serialize(answer, fmt).decode().splitlines()
        assert lines == [",".join(answer.variables), "chat,1.5,2020-01-01,2020-01-01T10:00:00Z,http://example.org/x,"
                         "7,1.5,true,2020,"]
        return
    back = ox.parse_query_results(serialize(answer, fmt), format=getattr(ox.QueryResultsFormat, RESULT_FORMATS[fmt]))
    assert [v.value for v in back.variables] == answer.variables
    rows = list(back)
    assert {k: rows[0][k] for k in answer.variables} == answer[0]


@pytest.mark.parametrize("fmt", list(GRAPH_FORMATS))
def test_graphs_round_trip_through_pyoxigraphs_writers(fmt):
    from linkkb import KnowledgeBase

    graph = KnowledgeBase("link").sparql('CONSTRUCT { <urn:a> <urn:b> "chat"@fr . <urn:a> <urn:c> "2020-01-01"^^xsd:date '
                                         '. <urn:a> <urn:d> [ <urn:e> 1 ] } WHERE {}', terms=True)
    fmt_ = getattr(ox.RdfFormat, GRAPH_FORMATS[fmt])
    back = list(ox.parse(serialize(graph, fmt), format=fmt_))
    objects = {q.object for q in back}
    assert ox.Literal("chat", language="fr") in objects and len(back) == 4
    assert ox.Literal("2020-01-01", datatype=ox.NamedNode(XSD + "date")) in objects


def test_a_format_of_the_other_kind_is_refused_by_name():
    with pytest.raises(DataFormatError, match="json, xml, csv, tsv"):
        serialize(True, "ttl")
    with pytest.raises(DataFormatError, match="ttl, nt"):
        serialize([], "json")


def test_linkkb_sparql_format(tmp_path):
    from linkkb import KnowledgeBase
    from linkkb.app.commands.sparql import FORMATS

    assert FORMATS == (*RESULT_FORMATS, *GRAPH_FORMATS)
    from conftest import make_observations

    with KnowledgeBase("link", path=tmp_path / "kb") as kb:
        kb.observe(make_observations())

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "linkkb.app.cli", "sparql", *args, "--kb", str(tmp_path / "kb")],
                              capture_output=True, timeout=120)

    r = cli('SELECT ?x WHERE { BIND("chat"@fr AS ?x) }', "--format", "tsv")
    assert r.returncode == 0 and r.stdout.decode().splitlines() == ["?x", '"chat"@fr']
    r = cli('SELECT ?x WHERE { BIND("chat"@fr AS ?x) }', "--format", "json")
    assert b'"xml:lang":"fr"' in r.stdout
    r = cli("CONSTRUCT { ?s a lk:Observation } WHERE { ?s a lk:Observation }", "--format", "nt")
    assert r.returncode == 0 and len(list(ox.parse(r.stdout, format=ox.RdfFormat.N_TRIPLES))) == 8
    r = cli("ASK {}", "--format", "ttl")
    assert r.returncode != 0 and b"json, xml, csv, tsv" in r.stderr
    r = cli('SELECT ?x WHERE { BIND("chat"@fr AS ?x) }')
    assert r.returncode == 0 and b"chat" in r.stdout                                  # a table by default
