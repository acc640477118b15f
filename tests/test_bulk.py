"""Streaming import and read-back (kb/bulk.py) on every store: same result as observe/dataset,
all or nothing on a bad row."""

from __future__ import annotations

import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.bulk import import_observations, iter_jsonl, read_dataset
from linkkb.ontology import DataFormatError, Observation, UnknownValueError, write_jsonl
from linkkb.sources import builtin_observations


def test_stream_import_and_read_back_match_observe_and_dataset(store_kind, tmp_path):
    obs = builtin_observations()[:300]
    write_jsonl(tmp_path / "w.jsonl", obs)
    streamed = KnowledgeBase("link", store=store_kind)
    assert import_observations(streamed, iter_jsonl(tmp_path / "w.jsonl"), source="bulk") == 300
    a = read_dataset(streamed)
    b = streamed.dataset()
    assert len(a) == len(b) == 300
    assert all(np.array_equal(x, y) for x, y in zip(a.rows, b.rows))
    assert list(a.object_ids) == list(b.object_ids) and list(a.instance_ids) == list(b.instance_ids)
    plain = KnowledgeBase("link", store="oxigraph")
    plain.observe(obs)
    c = plain.dataset()
    assert sorted(map(tuple, (r.tolist() for r in a.rows))) == sorted(map(tuple, (r.tolist() for r in c.rows)))
    assert streamed.stats().triples == plain.stats().triples


def test_bad_row_in_the_middle_leaves_the_kb_as_it_was(store_kind):
    kb = KnowledgeBase("link", store=store_kind)
    kb.observe({"class": "cup"}, object_id="first")
    before = kb.stats().triples

    def rows():
        for i in range(2000):
            yield Observation.make({"class": "cup", "material": "glass"}, object_id=i)
        yield Observation.make({"class": "cup", "material": "glas"}, object_id="bad")

    with pytest.raises(UnknownValueError, match="glass"):
        import_observations(kb, rows())
    assert kb.stats().triples == before and len(kb) == 1


def test_duplicate_and_existing_iris_are_refused(store_kind):
    kb = KnowledgeBase("link", store=store_kind)
    [iri] = kb.observe({"class": "cup"})
    dup = [Observation.make({"class": "bowl"}, iri="urn:linkkb:obs:x1")] * 2
    with pytest.raises(DataFormatError, match="twice"):
        import_observations(kb, iter(dup))
    with pytest.raises(DataFormatError, match="already in the KB"):
        import_observations(kb, iter([Observation.make({"class": "bowl"}, iri=iri)]))
    assert len(kb) == 1


def test_prefetched_keeps_order_hands_errors_to_the_reader_and_stops_its_helper():
    import threading

    from linkkb.bulk import prefetched

    assert list(prefetched((str(i) for i in range(2500)), chunk=100, depth=2)) == [str(i) for i in range(2500)]

    def bad():
        yield from ("a", "b")
        raise UnknownValueError("material", "glas", ["glass", "metal"])

    with pytest.raises(UnknownValueError, match="glass"):
        list(prefetched(bad(), chunk=1))
    endless = prefetched((str(i) for i in iter(int, 1)), chunk=10, depth=2)   # an endless producer
    assert next(endless) == "0"
    endless.close()                                  # the reader stops early: the helper must stop too
    assert not [t for t in threading.enumerate() if t.name == "linkkb-import-nquads"]


def test_import_with_and_without_prefetch_writes_the_same_observations():
    obs = builtin_observations()[:200]
    a, b = KnowledgeBase("link"), KnowledgeBase("link")
    assert import_observations(a, iter(obs), source="s") == import_observations(b, iter(obs), source="s", prefetch=False)
    ra, rb = read_dataset(a), read_dataset(b)
    assert [r.tolist() for r in ra.rows] == [r.tolist() for r in rb.rows] and a.stats().triples == b.stats().triples



def test_an_interrupt_while_the_helper_reads_rolls_the_import_back():
    kb = KnowledgeBase("link")
    kb.observe({"class": "cup"}, object_id="first")
    before = kb.stats().triples

    def rows():
        for i in range(3000):
            yield Observation.make({"class": "cup", "material": "glass"}, object_id=i)
        raise KeyboardInterrupt                      # as Ctrl-C would, inside the reading of the input

    with pytest.raises(KeyboardInterrupt):
        import_observations(kb, rows())
    assert kb.stats().triples == before and len(kb) == 1
