"""What a user's RDF file says about an observation beyond the schema is kept and exported back,
times keep their offset, and a bad literal or a bad file is one ``error:`` line naming its real line."""

from __future__ import annotations

import subprocess
import sys

import pyoxigraph as ox
import pytest

from linkkb import KnowledgeBase
from linkkb.io.rdf_read import BNODE_PREFIX
from linkkb.ontology import DataFormatError
from linkkb.ontology import namespaces as ns
from linkkb.sparql.results import TypedLiteral, term_of

LINKKB = [sys.executable, "-m", "linkkb"]
OBS = "urn:linkkb:obs:u1"
USER = f"""@prefix lk: <{ns.LK}> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix xsd: <{ns.XSD}> .
@prefix prov: <{ns.PROV}> .
@prefix ex: <http://example.org/> .
<{OBS}> a lk:Observation ; lk:ofObject <urn:linkkb:object:7> ;
  lk:class <{ns.VAL}class/cup> ; lk:material <{ns.VAL}material/glass> ;
  rdfs:label "tasse en verre"@fr , "glass cup"@en ;
  ex:mass "250"^^ex:grams ;
  ex:fill "0.35"^^xsd:decimal ;
  ex:bought "2026-01-02"^^xsd:date ;
  ex:seenBy [ rdfs:label "kitchen camera" ] ;
  prov:generatedAtTime "2026-12-12T10:00:00+05:30"^^xsd:dateTime .
"""
#: The triples of USER outside the schema, as (predicate, object) of the observation; the blank node
#: stands for whatever IRI the import gives it.
EXTRA = {("http://www.w3.org/2000/01/rdf-schema#label", '"tasse en verre"@fr'),
         ("http://www.w3.org/2000/01/rdf-schema#label", '"glass cup"@en'),
         ("http://example.org/mass", '"250"^^<http://example.org/grams>'),
         ("http://example.org/fill", f'"0.35"^^<{ns.XSD}decimal>'),
         ("http://example.org/bought", f'"2026-01-02"^^<{ns.XSD}date>'),
         ("http://example.org/seenBy", "BNODE")}
TIME = f'"2026-12-12T10:00:00+05:30"^^<{ns.XSD}dateTime>'


def _written(path, format: str) -> None:
    """USER in ``format`` (Oxigraph's writer), so every input format carries the same triples."""
    quads = ox.parse(USER, format=ox.RdfFormat.TURTLE)
    if format == "nq":
        quads = (ox.Quad(q.subject, q.predicate, q.object, ox.NamedNode(ns.OBSERVED_GRAPH)) for q in quads)
    fmt = {"ttl": ox.RdfFormat.TURTLE, "nq": ox.RdfFormat.N_QUADS, "jsonld": ox.RdfFormat.JSON_LD}[format]
    path.write_bytes(ox.serialize(quads, format=fmt))


def _about(quads, node: str) -> set[tuple[str, str]]:
    return {(q.predicate.value, str(q.object)) for q in quads if q.subject == ox.NamedNode(node)}


def _check_kept(quads) -> None:
    """The observation's extra triples, its offset time, and the blank node with its label."""
    about = _about(quads, OBS)
    [bnode] = [o for p, o in about if p == "http://example.org/seenBy"]
    assert bnode.startswith(f"<{BNODE_PREFIX}")
    assert EXTRA <= {(p, "BNODE" if o == bnode else o) for p, o in about}
    assert (ns.PROV_GENERATED_AT, TIME) in about
    assert _about(quads, bnode[1:-1]) == {("http://www.w3.org/2000/01/rdf-schema#label", '"kitchen camera"')}


@pytest.mark.parametrize("fmt", ["ttl", "nq", "jsonld"])
def test_triples_outside_the_schema_are_kept_and_exported(tmp_path, store_kind, fmt):
    _written(tmp_path / f"user.{fmt}", fmt)
    kb = KnowledgeBase("link", store=store_kind)
    assert kb.import_file(tmp_path / f"user.{fmt}") == 1
    [o] = kb.observations()
    assert dict(o.pairs) == {"class": "cup", "material": "glass"} and o.time == "2026-12-12T10:00:00+05:30"
    out = kb.export(tmp_path / "out.nq")
    _check_kept(list(ox.parse(path=str(out), format=ox.RdfFormat.N_QUADS)))
    langs = kb.sparql(f'SELECT ?l WHERE {{ <{OBS}> rdfs:label ?l FILTER(lang(?l) = "fr") }}')
    assert [str(r["l"]) for r in langs] == ["tasse en verre"]


def test_reimport_adds_nothing(tmp_path):
    (tmp_path / "user.ttl").write_text(USER)
    kb = KnowledgeBase("link")
    kb.import_file(tmp_path / "user.ttl")
    size = len(kb.store)
    assert kb.import_file(tmp_path / "user.ttl") == 0 and len(kb.store) == size


def test_decimal_and_nan_on_one_node(tmp_path):
    text = USER.replace('ex:fill "0.35"^^xsd:decimal ;', 'ex:fill "0.35"^^xsd:decimal ; ex:ratio "NaN"^^xsd:double ; '
                        'ex:top "INF"^^xsd:double ;')
    (tmp_path / "nan.ttl").write_text(text)
    kb = KnowledgeBase("link")
    assert kb.import_file(tmp_path / "nan.ttl") == 1
    rows = {str(r["p"]): r["o"] for r in kb.sparql(f"SELECT ?p ?o WHERE {{ <{OBS}> ?p ?o FILTER(isLiteral(?o)) }}")}
    nan, inf = rows["http://example.org/ratio"], rows["http://example.org/top"]
    # INF and NaN come back alike: the xsd:double lexical form, which writes the same term again
    assert isinstance(nan, TypedLiteral) and isinstance(inf, TypedLiteral)
    assert (str(nan), nan.datatype, str(inf), inf.datatype) == ("NaN", ns.XSD + "double", "INF", ns.XSD + "double")
    assert term_of(inf) == ox.Literal("INF", datatype=ox.NamedNode(ns.XSD + "double"))
    assert term_of(float("-inf")) == ox.Literal("-INF", datatype=ox.NamedNode(ns.XSD + "double"))


def _cli_import(tmp_path, name: str, text: str) -> subprocess.CompletedProcess:
    (tmp_path / name).write_text(text)
    return subprocess.run(LINKKB + ["import", name, "--kb", "kb"], cwd=tmp_path, capture_output=True, text=True)


def _line(text: str, part: str) -> int:
    return next(n for n, line in enumerate(text.splitlines(), 1) if part in line)


@pytest.mark.parametrize("literal", ['"three"^^xsd:integer', '"2026-13-01"^^xsd:date', '"yes"^^xsd:boolean',
                                     '"1,5"^^xsd:decimal'])
def test_an_ill_typed_literal_is_one_error_line(tmp_path, literal):
    text = USER.replace('"250"^^ex:grams', literal)
    line = _line(text, literal)
    assert line == 9
    done = _cli_import(tmp_path, "bad.ttl", text)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.splitlines() == [done.stderr.strip()], done.stderr        # one line, no traceback
    assert done.stderr.startswith(f"error: bad.ttl:{line}: ") and "not a valid xsd:" in done.stderr
    assert not (tmp_path / "kb").exists()                                        # nothing half-written


def test_a_bad_time_names_its_line(tmp_path):
    text = USER.replace("2026-12-12T10:00:00+05:30", "2026-12-12 at ten")
    done = _cli_import(tmp_path, "t.ttl", text)
    assert done.returncode == 2 and done.stderr.startswith(f"error: t.ttl:{_line(text, 'at ten')}: ") and len(done.stderr.splitlines()) == 1


def test_a_syntax_error_names_a_real_line(tmp_path):
    done = _cli_import(tmp_path, "two.ttl", f"@prefix ex: <http://example.org/> .\nex:a ex:b ex:c ex:d .\n")
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1
    assert done.stderr.startswith("error: two.ttl:2: cannot parse as turtle") and "b'" not in done.stderr


def test_blank_observation_node_keeps_its_extras(tmp_path):
    text = USER.replace(f"<{OBS}> a lk:Observation", "[] a lk:Observation")
    (tmp_path / "b.ttl").write_text(text)
    kb = KnowledgeBase("link")
    assert kb.import_file(tmp_path / "b.ttl") == 1
    node = kb.observations()[0].iri
    about = {(str(r["p"]), r["o"]) for r in kb.sparql(f"SELECT ?p ?o WHERE {{ <{node}> ?p ?o }}")}
    assert ("http://example.org/mass", TypedLiteral("250", "http://example.org/grams")) in about


def test_reading_a_missing_file(tmp_path):
    with pytest.raises(DataFormatError, match="no such data file"):
        KnowledgeBase("link").import_file(tmp_path / "nothing.ttl")
