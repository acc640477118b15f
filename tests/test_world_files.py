"""A generated world written in every input format the KB reads, and read back through the whole
path: file -> KB / evaluation harness -> answer (the exact posterior must survive the trip)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.harness import evaluate
from linkkb.ontology import QueryBatch
from linkkb.ontology.generators.family import generate_world, value_names
from linkkb.reasoners.bayes import Bayes
from linkkb.io.sources import load_observations
from linkkb.world_files import write_world_files

SHAPE = dict(n_classes=4, n_object_roles=7, n_situation_roles=5, objects_per_class=6, instances_per_object=5,
             max_values=8, n_multi=2, n_interactions=2, noise=0.1, missing=0.15)


@pytest.fixture(scope="module")
def world():
    return generate_world(5, **SHAPE)


@pytest.fixture(scope="module")
def files(world, tmp_path_factory):
    return write_world_files(world, tmp_path_factory.mktemp("world"))


def _key(observations):
    return sorted((o.object_id, o.instance_id, frozenset(o.pairs)) for o in observations)


@pytest.mark.parametrize("fmt", ["jsonl", "pkl", "ttl", "nq"])
def test_every_format_reads_back_exactly(world, files, fmt):
    schema, obs = load_observations([files[fmt]], files["schema"])
    assert schema == world.schema and schema.name == world.schema.name
    assert _key(obs) == _key(world.observations)


def test_pickle_is_raw_link_layout(world, files):
    object_data, instance_data = pickle.loads(files["pkl"].read_bytes())
    inst = next(iter(instance_data.values()))
    assert {"id", "iid", "state_description"} <= set(inst)
    keys = set().union(*instance_data.values(), *object_data.values())
    assert "purity" in keys and "specific_place" in keys              # raw LINK names
    assert "cleanliness" not in keys and "location" not in keys
    assert all("class" in o and "name" in o for o in object_data.values())
    # noise and missing roles are per-instance overrides of the object's own value
    assert any(k in inst2 for inst2 in instance_data.values() for k in ("material", "class"))
    assert any(v is None for inst2 in instance_data.values() for v in inst2.values())


def test_pickle_under_infer_ignores_and_names_the_keys_link_does_not_know(world, files):
    with pytest.warns(UserWarning, match="finish"):
        schema, obs = load_observations([files["pkl"]], "infer")
    assert "finish" not in schema.role_names and "cleanliness" in schema.role_names


@pytest.mark.parametrize("fmt", ["jsonl", "pkl"])
def test_file_to_kb_to_answer_is_the_exact_posterior(world, files, fmt):
    kb = KnowledgeBase.from_sources([files[fmt]], schema=files["schema"])
    assert kb.name == world.name
    kb.train("bayes")
    cls = value_names(world.roles[0])[1]
    other = next(r for r in world.roles if r.level == "situation" and r.kind != "multi")
    d = kb.ask({"class": cls}, target=other.name, reasoner="bayes")
    direct = Bayes(world.schema)
    s = world.schema
    p = direct.predict(QueryBatch.from_lists([[s.value_id("class", cls)]], [s.role_id(other.name)]))[0]
    expect = {s.value_name(g)[1]: p[g] for g in range(*s.role_slice(other.name).indices(s.n_values)[:2])}
    got = {v: float(q) for v, q in zip(d.values, d.probs)}
    assert got.keys() == expect.keys()
    for v in expect:
        assert got[v] == pytest.approx(expect[v], abs=1e-9)


@pytest.mark.parametrize("fmt", ["jsonl", "pkl"])
def test_file_to_harness_scores_bayes_exactly(world, files, fmt):
    res = evaluate(["bayes", "cooccur"], data=[files[fmt]], schema=files["schema"], task="missing-one", seeds=[0])
    bayes = res.get("bayes")
    assert bayes.status == "ok", bayes.error
    # the same split and queries computed directly on the world
    from linkkb.reasoners.metrics import candidate_mask, filtered_mask_fast, missing_one, realistic_rank

    tr, va, te = world.split(0)
    batch, true, _ = missing_one(te)
    cand = filtered_mask_fast(batch, true, candidate_mask(world.schema, batch), [tr, va, te])
    mrr = float(np.mean(1 / realistic_rank(Bayes(world.schema).predict(batch), true, cand)))
    assert bayes.metric("missing-one")[0] == pytest.approx(mrr, abs=1e-12)
    assert bayes.metric("missing-one")[0] > res.get("cooccur").metric("missing-one")[0]


def test_cli_evaluates_a_world_pickle(files, capsys):
    from linkkb.app.cli import main

    rc = main(["evaluate", "--reasoners", "bayes,cooccur", "--data", str(files["pkl"]), "--schema",
               str(files["schema"]), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0 and "bayes" in out and "not applicable" not in out


def test_unknown_format_is_refused(world, tmp_path):
    with pytest.raises(ValueError, match="jsonl"):
        write_world_files(world, tmp_path, formats=("jsonl", "csv"))
