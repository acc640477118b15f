"""The streaming read-back (kb/facts/dataset.py) gives what the record path gives, and the import's
helper thread (kb/io/prefetch.py) keeps order and errors."""

from __future__ import annotations

import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.facts.dataset import read_dataset
from linkkb.facts.reading import records_dataset
from linkkb.ontology import UnknownValueError, write_jsonl
from linkkb.io.sources import builtin_observations


def test_stream_import_and_read_back_match_observe_and_dataset(store_kind, tmp_path):
    obs = builtin_observations()[:300]
    write_jsonl(tmp_path / "w.jsonl", obs)
    streamed = KnowledgeBase("link", store=store_kind)
    assert streamed.import_file(tmp_path / "w.jsonl") == 300
    a = read_dataset(streamed.facts)
    b = records_dataset(streamed.facts)          # the reference path, triple by triple, on any store
    assert a.name == b.name
    assert len(a) == len(b) == 300
    assert all(np.array_equal(x, y) for x, y in zip(a.rows, b.rows))
    assert list(a.object_ids) == list(b.object_ids) and list(a.instance_ids) == list(b.instance_ids)
    plain = KnowledgeBase("link", store="oxigraph")
    plain.observe(obs)
    c = plain.dataset()
    assert sorted(map(tuple, (r.tolist() for r in a.rows))) == sorted(map(tuple, (r.tolist() for r in c.rows)))
    assert streamed.stats().triples == plain.stats().triples


def test_prefetched_keeps_order_hands_errors_to_the_reader_and_stops_its_helper():
    import threading

    from linkkb.io.prefetch import prefetched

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
