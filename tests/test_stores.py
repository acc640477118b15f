"""Both store backends behind one interface: atomic writes, queries, on-disk persistence."""

from __future__ import annotations

import gc

import pytest

from linkkb import KnowledgeBase
from linkkb.ontology import Observation, SchemaError, UnknownValueError, write_jsonl
from linkkb.ontology import namespaces as ns
from linkkb.store.rdflib_store import MemoryStore
from linkkb.store.base import IRI, StoreError, nt_iri, nt_literal
from linkkb.store.factory import open_store

G = nt_iri(ns.OBSERVED_GRAPH)


def lines(n: int, start: int = 0) -> list[str]:
    texts = ['say "%d"\n' % i for i in range(start, start + n)]
    return [f"<urn:x:{i}> <urn:p> {nt_literal(t)} {G} .\n" for i, t in zip(range(start, start + n), texts)]


def test_add_query_count(store_kind):
    store = open_store(store_kind)
    store.add_nquads(lines(10) + [f"<urn:x:0> <urn:q> {nt_literal(3, ns.XSD + 'integer')} {G} .\n"])
    assert store.count() == 11 and store.count(ns.OBSERVED_GRAPH) == 11 and store.count(ns.PREDICTED_GRAPH) == 0
    rows = store.query("SELECT ?o WHERE { <urn:x:3> <urn:p> ?o }")
    assert rows.tuples() == [('say "3"\n',)]
    n = store.query("SELECT ?n WHERE { <urn:x:0> <urn:q> ?n }")[0]["n"]
    assert n == 3 and isinstance(n, int)
    s = store.query("SELECT ?s WHERE { ?s <urn:q> ?n }")[0]["s"]
    assert isinstance(s, IRI) and s == "urn:x:0"
    assert store.query("ASK { <urn:x:9> ?p ?o }") is True
    store.update("DELETE { GRAPH ?g { <urn:x:9> ?p ?o } } WHERE { GRAPH ?g { <urn:x:9> ?p ?o } }")
    assert store.count() == 10


def test_rdflib_batch_undone_on_failure(monkeypatch):
    store = MemoryStore()
    store.add_nquads(lines(5))
    real_add, calls = store._ds.store.add, []

    def failing_add(triple, context, quoted=False):
        calls.append(1)
        if len(calls) == 7:
            raise MemoryError("simulated failure in the middle of a batch")
        return real_add(triple, context, quoted)

    monkeypatch.setattr(store._ds.store, "add", failing_add)
    with pytest.raises(MemoryError):
        store.add_nquads(lines(10, start=3))       # 3..4 exist already, 5..12 are new
    monkeypatch.undo()
    assert store.count() == 5
    assert {r["s"] for r in store.query("SELECT ?s WHERE { ?s ?p ?o }")} == {f"urn:x:{i}" for i in range(5)}


def test_unknown_store_kind():
    with pytest.raises(StoreError, match="did you mean 'oxigraph'"):
        open_store("oxigraf")
    with pytest.raises(StoreError, match="cannot live on disk"):
        open_store("memory", "/tmp/nowhere")


def test_failed_import_in_the_middle_changes_nothing(store_kind, tmp_path, observations):
    kb = KnowledgeBase("link", store=store_kind)
    kb.observe(observations)
    rows = [Observation.make({"class": "cup", "material": "glass"}, object_id=i) for i in range(100)]
    rows.insert(50, Observation.make({"class": "cup", "material": "unobtainium"}, object_id="bad"))
    write_jsonl(tmp_path / "bad.jsonl", rows)
    snapshot = sorted(map(str, kb.sparql("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }")))
    count = kb.stats().triples
    with pytest.raises(UnknownValueError, match="unobtainium"):
        kb.import_file(tmp_path / "bad.jsonl")
    assert kb.stats().triples == count
    assert sorted(map(str, kb.sparql("CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o }"))) == snapshot


def test_on_disk_kb_survives_restart(tmp_path, observations):
    path = tmp_path / "kb"
    kb = KnowledgeBase("link", store="oxigraph", path=path)
    nodes = kb.observe(observations)
    want = sorted((o.iri, o.pairs, o.time) for o in kb.observations())
    kb.close()
    del kb
    gc.collect()
    again = KnowledgeBase(path=path)                      # schema and store kind come from the folder
    assert again.schema.name == "link" and again.store.kind == "oxigraph"
    assert sorted((o.iri, o.pairs, o.time) for o in again.observations()) == want
    assert set(nodes) == {o.iri for o in again.observations()}
    again.observe({"class": "bowl"})
    again.close()
    del again
    gc.collect()
    with KnowledgeBase(path=path) as third:
        assert len(third) == len(observations) + 1
    with pytest.raises(SchemaError, match="uses schema 'link'"):
        KnowledgeBase(schema=_other_schema(), path=path)


def _other_schema():
    from linkkb.ontology import Schema

    return Schema.infer([[("shape", "blob")]], name="other")


def test_oxigraph_rolls_back_a_write_that_fails_mid_stream(tmp_path, observations):
    """Validation passes, Oxigraph has already parsed thousands of quads of the stream, then the
    stream fails: the on-disk store holds exactly what it held before, also after reopening."""
    import linkkb.facts.rdf as rdf_io
    from linkkb.ontology import Observation

    path = tmp_path / "kb"
    kb = KnowledgeBase("link", path=path)
    kb.observe(observations)
    before = sorted(kb.store.query("SELECT ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } }").tuples())
    batch = [Observation.make({"class": "cup", "room": "kitchen"}, object_id=f"n{i}") for i in range(5000)]
    encode = rdf_io.Encoder.observation
    seen = []

    def fails_late(self, *args):
        seen.append(1)
        if len(seen) == 4500:          # long after the store started reading (chunks of 2000 nodes)
            raise OSError("the disk went away")
        return encode(self, *args)

    rdf_io.Encoder.observation = fails_late
    try:
        kb.facts.codec.encoder = rdf_io.Encoder(kb.schema)
        with pytest.raises(OSError, match="the disk went away"):
            kb.observe(batch)
    finally:
        rdf_io.Encoder.observation = encode
    assert len(seen) == 4500
    assert sorted(kb.store.query("SELECT ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } }").tuples()) == before
    kb.close()
    with KnowledgeBase(path=path, read_only=True) as again:
        assert len(again) == len(observations)
        assert sorted(again.store.query("SELECT ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } }").tuples()) == before
