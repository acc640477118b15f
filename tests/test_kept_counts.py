"""The counts ``linkkb stats`` reads are kept beside an on-disk store: an import or ``observe`` adds
to them, any other write makes them stale (the next ``stats`` counts again), and they always equal
a fresh count of the store."""

from __future__ import annotations

from linkkb import KnowledgeBase
from linkkb.facts import counts, reading
from linkkb.io.sources import builtin_observations
from linkkb.ontology import Observation, write_jsonl


def _same_as_counted(kb: KnowledgeBase) -> None:
    kept = kb.stats()
    assert counts.load(kb.store) is not None                  # kept (or just counted and kept)
    assert kept == reading._counted(kb.facts)


def test_kept_counts_follow_every_write(tmp_path):
    obs = builtin_observations()
    write_jsonl(tmp_path / "a.jsonl", obs[:300])
    write_jsonl(tmp_path / "b.jsonl", obs[200:500])          # overlaps a: 100 skipped, new and old objects
    kb = KnowledgeBase("link", path=tmp_path / "kb")
    kb.import_file(tmp_path / "a.jsonl")
    assert counts.load(kb.store) is not None                  # the import kept them, nothing was scanned
    _same_as_counted(kb)
    kb.import_file(tmp_path / "b.jsonl")
    assert counts.load(kb.store) is not None
    _same_as_counted(kb)
    kb.observe(Observation.make({"class": "cup", "material": "glass"}, object_id="new-1"))
    kb.observe(Observation.make({"class": "cup"}, object_id="new-1"))
    _same_as_counted(kb)
    kb.infer(roles="room")                                    # predictions: another kind of write
    assert counts.load(kb.store) is None
    _same_as_counted(kb)
    kb.close()
    with KnowledgeBase.open(tmp_path / "kb", read_only=True) as reader:
        assert counts.load(reader.store) is not None and reader.stats().observations == 502


def test_counts_made_before_a_write_are_not_kept(tmp_path, observations):
    kb = KnowledgeBase("link", path=tmp_path / "kb")
    kb.observe(observations)
    before = kb.store.write_token()
    kb.update("DELETE WHERE { GRAPH <urn:linkkb:observed> { ?s <https://w3id.org/linkkb/ontology#color> ?c } }")
    assert kb.store.write_token() != before and counts.load(kb.store) is None
    counts.save(kb.store, {"observations": -1}, before)        # a count that started before the update
    assert counts.load(kb.store) is None                       # is not kept
    _same_as_counted(kb)
    kb.close()
