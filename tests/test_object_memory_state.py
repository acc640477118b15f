"""Object memory's state kept in the KB folder: the summary of all observations and the static
answers about every object are the same read back, recomputed, or extended by new observations,
and a new process answers from them without loading the static model."""

from __future__ import annotations

import numpy as np
import pytest

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import Observation
from linkkb.ontology.generators.temporal import TemporalHousehold


def found(kb: KnowledgeBase) -> list[tuple]:
    return [(f.object_id, f.probability, tuple(f.place.items()), f.place_probability, f.last_seen)
            for f in kb.find("class=cup", top_k=20)]


def same_found(a: list[tuple], b: list[tuple]) -> None:
    assert [x[0] for x in a] == [x[0] for x in b] and [x[2] for x in a] == [x[2] for x in b]
    np.testing.assert_allclose([x[1] for x in a], [x[1] for x in b], rtol=1e-12)
    np.testing.assert_allclose([x[3] for x in a], [x[3] for x in b], rtol=1e-12)


@pytest.fixture()
def world_kb(tmp_path):
    """A temporal household KB folder with a stored cooccur model and its first answers kept."""
    w = TemporalHousehold(4, n_objects=12)
    obs, _, _ = w.sample()
    path = tmp_path / "kb"
    with KnowledgeBase(schema=w.schema, path=path) as kb:
        kb.observe(obs[:-20])
        kb.train("cooccur", save=True)
        first = found(kb)
    return path, obs, first


def test_a_new_process_answers_from_the_kept_state_without_the_static_model(world_kb):
    from linkkb.memory.objects import memory_of

    path, _, first = world_kb
    assert (path / "memory" / "summary.safetensors").exists()
    assert list((path / "memory").glob("answers-cooccur.safetensors"))
    with KnowledgeBase(path=path, read_only=True) as kb:
        same_found(found(kb), first)
        ask = kb.ask({}, "location", object=first[0][0])
        assert "cooccur" not in kb.models.models           # every answer came from the kept rows
        assert memory_of(kb).models                         # the temporal fit was loaded, not refitted
    for name in ("summary.safetensors", "answers-cooccur.safetensors"):
        (path / "memory" / name).unlink()
    with KnowledgeBase(path=path, read_only=True) as kb:    # recomputed from the observation arrays
        same_found(found(kb), first)
        again = kb.ask({}, "location", object=first[0][0])
        assert "cooccur" in kb.models.models
    assert ask.values == again.values
    np.testing.assert_allclose(ask.probs, again.probs, rtol=1e-12)


def test_observe_extends_the_kept_state_as_a_fresh_computation_gives_it(world_kb):
    from linkkb.facts import observed as state
    from linkkb.memory import kept, summary
    from linkkb.memory.objects import memory_of

    path, obs, _ = world_kb
    with KnowledgeBase(path=path) as kb:
        memory = memory_of(kb)
        found(kb)
        before = dict(zip(memory.ids, memory.digests.tolist()))
        kb.observe(obs[-20:] + [Observation.make("class=cup location=in_sink room=kitchen", "new-cup",
                                                 time="2100-01-01T00:00:00Z")])
        seen = {str(o.object_id) for o in obs[-20:]} | {"new-cup"}
        after = dict(zip(memory.ids, memory.digests.tolist()))
        assert {o for o in after if before.get(o) != after[o]} == seen          # only those observed
        version = kb.data_version
        written = found(kb)
        arrays = state.load(path, version)
        assert arrays is not None
        fresh = summary.extended(kb.schema, None, arrays, 0)
        kept_sum = summary.load(path, version, kb.schema, len(arrays.object_ids))
        assert kept_sum is not None
        for name in ("counts", "n_obs", "first", "last", "untimed", "sums"):
            assert np.array_equal(getattr(kept_sum, name), getattr(fresh, name)), name
        assert all(np.array_equal(kept_sum.places[k], fresh.places[k]) for k in fresh.places)
        key = next(iter(memory.answers))
        rows = kept.load(path, key, kb.schema)
        assert rows is not None and np.array_equal(rows.digests, memory.digests)
    with KnowledgeBase(path=path, read_only=True) as kb, pytest.warns(UserWarning, match="changed since"):
        same_found(found(kb), written)                  # the stored model is stale now: it says so
    (path / "memory" / "answers-cooccur.safetensors").unlink()
    with KnowledgeBase(path=path, read_only=True) as kb, pytest.warns(UserWarning, match="changed since"):
        same_found(found(kb), written)


def test_a_retrained_static_model_is_never_answered_for_by_the_old_rows(world_kb):
    from linkkb.memory.defaults import memory_reasoner

    path, obs, _ = world_kb
    with KnowledgeBase(path=path) as kb:
        old = memory_reasoner(kb.models).key
        kb.observe(obs[-20:])
        kb.train("cooccur", save=True)
        new = memory_reasoner(kb.models).key
        assert old != new and old.startswith("cooccur:") and new.startswith("cooccur:")
        written = found(kb)
    with KnowledgeBase(path=path, read_only=True) as kb:
        same_found(found(kb), written)
        assert "cooccur" not in kb.models.models



def test_the_grouped_walk_and_the_sparql_scan_read_the_same_observations(world_kb):
    from linkkb.facts import observed

    path, _, _ = world_kb
    with KnowledgeBase(path=path) as kb:
        assert kb.store.capabilities.grouped_quads
        walked = observed.scan(kb.facts)
        selected = list(observed.selected_rows(kb.facts))     # the path of stores that cannot stream grouped quads

    def rows(o: observed.Observed) -> list[tuple]:
        return sorted((o.object_ids[o.obj[i]], float(o.times[i]), tuple(sorted(o.ids[o.indptr[i]:o.indptr[i + 1]])))
                      for i in range(len(o)))

    assert len(walked) == len(selected) > 0
    iri_to_id = kb.facts.encoder.iri_to_id
    from linkkb.ontology.histories import readable_time
    want = sorted((obj, float(readable_time(t)), tuple(sorted(iri_to_id[v] for v in vs if v in iri_to_id)))
                  for obj, t, vs in selected)
    assert rows(walked) == want
