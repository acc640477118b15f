"""RDF files back into observations (Turtle, N-Quads, N-Triples, TriG, JSON-LD) and export."""

from __future__ import annotations

import pytest

from linkkb import KnowledgeBase
from linkkb.ontology import DataFormatError, Distribution, Schema
from linkkb.ontology import namespaces as ns
from linkkb.io.rdf_read import read_rdf_observations

TURTLE = f"""
@prefix lk: <{ns.LK}> .
@prefix prov: <{ns.PROV}> .
@prefix xsd: <{ns.XSD}> .
<urn:linkkb:obs:8f2c> a lk:Observation ;
    lk:ofObject <urn:linkkb:object:17> ;
    lk:class <{ns.VAL}class/cup> ;
    lk:color <{ns.VAL}color/clear> , <{ns.VAL}color/blue> ;
    lk:location <{ns.VAL}location/in_sink> ;
    prov:wasGeneratedBy <urn:linkkb:run:perception-3> ;
    prov:generatedAtTime "2026-12-12T10:00:00Z"^^xsd:dateTime .
<urn:linkkb:run:perception-3> a prov:Activity .
"""


def test_read_turtle_as_architecture(tmp_path):
    (tmp_path / "a.ttl").write_text(TURTLE)
    [o] = read_rdf_observations(tmp_path / "a.ttl", "turtle")
    assert o.iri == "urn:linkkb:obs:8f2c" and o.object_id == "17" and o.source == "perception-3"
    assert sorted(o.pairs) == [("class", "cup"), ("color", "blue"), ("color", "clear"), ("location", "in_sink")]
    assert o.time == "2026-12-12T10:00:00Z"


@pytest.mark.parametrize("fmt,suffix", [("nq", "nq"), ("trig", "trig"), ("ttl", "ttl"), ("nt", "nt")])
def test_export_then_read_back(kb, tmp_path, fmt, suffix):
    about = kb.observations()[0].iri
    kb.write_predictions(about, Distribution.from_scores(["room"], ["kitchen"], [1.0], "x"))
    path = kb.export(tmp_path / f"kb.{suffix}", fmt)
    back = read_rdf_observations(path)
    assert len(back) == 8                                   # predictions are never observations
    assert sorted((o.iri, sorted(o.pairs)) for o in back) == sorted((o.iri, sorted(o.pairs)) for o in kb.observations())


def test_json_ld(tmp_path):
    import rdflib

    g = rdflib.Graph()
    g.parse(data=TURTLE, format="turtle")
    (tmp_path / "a.jsonld").write_text(g.serialize(format="json-ld"))
    [o] = read_rdf_observations(tmp_path / "a.jsonld")
    assert o.values("location") == ["in_sink"]
    kb = KnowledgeBase("link")
    assert kb.import_file(tmp_path / "a.jsonld") == 1 and kb.observations()[0].iri == "urn:linkkb:obs:8f2c"


def test_names_needing_escapes_round_trip(tmp_path, store_kind):
    schema = Schema.infer([[("class", "tea pot"), ("room", "kid's room"), ("note", 'say "hi" / <now>')]])
    kb = KnowledgeBase(schema, store=store_kind)
    kb.observe({"class": "tea pot", "room": "kid's room", "note": 'say "hi" / <now>'}, object_id="a b/c")
    for fmt in ("nq", "ttl"):
        path = kb.export(tmp_path / f"x.{fmt}")
        [o] = read_rdf_observations(path)
        assert dict(o.pairs) == {"class": "tea pot", "room": "kid's room", "note": 'say "hi" / <now>'}
        assert o.object_id == "a b/c"
    assert kb.observations()[0].object_id == "a b/c"


def test_bad_rdf(tmp_path):
    (tmp_path / "bad.ttl").write_text("this is not turtle")
    with pytest.raises(DataFormatError, match="cannot parse"):
        read_rdf_observations(tmp_path / "bad.ttl")
    (tmp_path / "odd.ttl").write_text(TURTLE.replace(f"{ns.VAL}class/cup", "http://example.org/cup"))
    with pytest.raises(DataFormatError, match="not a value IRI"):
        read_rdf_observations(tmp_path / "odd.ttl")
    with pytest.raises(DataFormatError, match="unknown RDF format"):
        read_rdf_observations(tmp_path / "odd.ttl", "xml-ish")
