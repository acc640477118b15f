"""The evaluation harness: ranks, the filtered setting, known-k novelty, query files, split files,
reasoner isolation, JSON and the CLI. Hand-built tiny data and stand-in reasoners keep it fast."""

from __future__ import annotations

import json

import numpy as np
import pytest

from linkkb.ontology import (DataFormatError, Dataset, Observation, QueryBatch, QueryError, Role, Schema,
                             write_jsonl)
from linkkb.reasoners.base import Reasoner, normalise_rows
from linkkb.harness import evaluate           # the harness over files (the KB layer reads them)
from linkkb.reasoners.evaluation import (Splits, known_k_queries, missing_one_queries, object_search_queries,
                                         parse_seeds, read_query_file, write_query_file)
from linkkb.reasoners.metrics import candidate_mask, realistic_rank

# ---- tiny world -------------------------------------------------------------------------------------

SCHEMA = Schema([Role("class", ("cup", "bowl")), Role("color", ("red", "blue", "green"), multi_valued=True),
                 Role("room", ("kitchen", "bath")), Role("location", ("sink", "shelf", "table"))], name="tiny")


def ds(rows: list[list[tuple[str, str]]], part: str, prefix: str) -> Dataset:
    obs = [Observation.make(r, f"{prefix}{i}", f"{prefix}{i}") for i, r in enumerate(rows)]
    return Dataset.from_observations(SCHEMA, obs, name="tiny").subset(np.arange(len(obs)), part)


def pairs(text: str) -> list[tuple[str, str]]:
    return [tuple(p.split("=")) for p in text.split()]  # type: ignore[misc]


def gid(role: str, value: str) -> int:
    return SCHEMA.value_id(role, value)


class ById(Reasoner):
    """Stand-in: a candidate's score grows with its value id (ranks are computable by hand)."""

    name = "by-id"

    def fit(self, train, valid=None, seed=0, progress=False):
        return self

    def predict(self, queries: QueryBatch) -> np.ndarray:
        scores = np.tile(np.arange(1, self.schema.n_values + 1, dtype=np.float64), (len(queries), 1))
        return normalise_rows(scores, queries, self.schema)


class Uniform(ById):
    name = "uniform"
    exact_joint = True

    def predict(self, queries: QueryBatch) -> np.ndarray:
        return normalise_rows(np.ones((len(queries), self.schema.n_values)), queries, self.schema)


class HouseholdOnly(ById):
    name = "household-only"
    applies_to = ("household",)


class Broken(ById):
    name = "broken"

    def predict(self, queries):
        raise RuntimeError("boom")


def toy_rows(n_obj: int = 24, seed: int = 0) -> list[Observation]:
    rng = np.random.default_rng(seed)
    out = []
    for o in range(n_obj):
        cls = ["cup", "bowl"][o % 2]
        colors = list(rng.choice(["red", "blue", "green"], size=1 + o % 2, replace=False))
        for j in range(3):
            room = ["kitchen", "bath"][int(rng.integers(2))]
            loc = ["sink", "shelf", "table"][int(rng.integers(3))]
            out.append(Observation.make([("class", cls)] + [("color", c) for c in colors]
                                        + [("room", room), ("location", loc)], o, f"{o}-{j}"))
    return out


@pytest.fixture
def toy_file(tmp_path):
    path = tmp_path / "toy.jsonl"
    write_jsonl(path, rich_observations())
    return path


# ---- realistic rank -----------------------------------------------------------------------------------

def test_realistic_rank_hand_computed():
    scores = np.array([[0.4, 0.4, 0.1, 0.4],     # true tied with two others: 1 + 0 + 2/2 = 2
                       [0.1, 0.5, 0.3, 0.1],     # true strictly best: 1
                       [0.3, 0.3, 0.3, 0.1],     # true last, none tied: 1 + 3 = 4 ... (0.1 < three)
                       [0.2, 0.2, 0.2, 0.2]])    # all tied among 4: 1 + 3/2 = 2.5
    true = np.array([0, 1, 3, 2])
    cand = np.ones_like(scores, dtype=bool)
    assert realistic_rank(scores, true, cand).tolist() == [2.0, 1.0, 4.0, 2.5]
    # removing a tied competitor (the filtered setting) moves the rank by one half
    cand[0, 3] = False
    assert realistic_rank(scores, true, cand)[0] == 1.5


# ---- filtered setting ---------------------------------------------------------------------------------

def test_filtered_setting_removes_exactly_the_completing_values():
    train = ds([pairs("class=cup color=red room=kitchen location=sink")], "train", "a")
    valid = ds([pairs("class=cup color=red room=bath location=sink")], "valid", "b")
    test = ds([pairs("class=cup color=blue room=kitchen location=sink"),
               pairs("class=cup color=green room=bath location=sink"),
               pairs("class=bowl color=red color=blue room=bath location=shelf")], "test", "c")
    q = missing_one_queries(Splits(train, valid, test, "files"))
    got = {}
    for known, true, cand in zip(q.batch.known_lists(), q.true, q.candidates):
        got[(frozenset(SCHEMA.value_name(int(k)) for k in known), SCHEMA.value_name(int(true)))] = \
            {SCHEMA.value_name(int(v))[1] for v in np.flatnonzero(cand)}
    cup_kitchen_sink = frozenset(pairs("class=cup room=kitchen location=sink"))
    assert got[(cup_kitchen_sink, ("color", "blue"))] == {"blue", "green"}          # red: train completes it
    cup_bath_sink = frozenset(pairs("class=cup room=bath location=sink"))
    assert got[(cup_bath_sink, ("color", "green"))] == {"green", "blue"}           # red: valid completes it
    assert got[(frozenset(pairs("color=blue room=kitchen location=sink")), ("class", "cup"))] == {"cup", "bowl"}
    # multi-valued target: the known blue is no candidate; nothing else completes it
    bowl = frozenset(pairs("class=bowl color=blue room=bath location=shelf"))
    assert got[(bowl, ("color", "red"))] == {"red", "green"}
    # a test observation filters another test query too
    test2 = ds([pairs("class=cup color=blue room=kitchen location=sink"),
                pairs("class=cup color=blue room=kitchen location=table")], "test", "d")
    q2 = missing_one_queries(Splits(train, valid.subset([]), test2, "files"))
    loc_rows = np.flatnonzero(q2.batch.target == SCHEMA.role_id("location"))
    assert [set(np.flatnonzero(q2.candidates[i])) for i in loc_rows] == \
        [{gid("location", "sink"), gid("location", "shelf")}, {gid("location", "shelf"), gid("location", "table")}]
    # and nothing else is removed but color red of the first (the train observation completes it)
    assert q2.candidates.sum() == candidate_mask(SCHEMA, q2.batch).sum() - 3


# ---- known-k -----------------------------------------------------------------------------------------

RICH_ROLES = ["color", "class", "room", "location", "cleanliness", "fullness"]


def rich_observations(n_obj: int = 30, seed: int = 1) -> list[Observation]:
    """Random observations over a larger vocabulary, so that novel relations exist for most k."""
    rng = np.random.default_rng(seed)
    obs = []
    for o in range(n_obj):
        fixed = [("color", f"c{j}") for j in rng.choice(6, 2, replace=False)] + [("class", f"k{rng.integers(6)}")]
        for j in range(3):
            obs.append(Observation.make(fixed + [(r, f"{r[0]}{rng.integers(6)}") for r in RICH_ROLES[2:]], o, f"{o}-{j}"))
    return obs


def rich_dataset() -> Dataset:
    obs = rich_observations()
    return Dataset.from_observations(Schema.infer(o.pairs for o in obs), obs, name="rich")


def test_known_k_samples_are_novel_deterministic_and_filtered():
    full = rich_dataset()
    schema = full.schema
    train, valid, test = full.split(0)
    splits = Splits(train, valid, test, "seed")
    q = known_k_queries(splits, seed=3, k_max=17, samples=40)
    assert q.ks == [1, 2, 3, 4, 5, 6]                       # capped by the arity (7 pairs)
    seen = [set(r.tolist()) for r in list(train.rows) + list(valid.rows)]
    everything = seen + [set(r.tolist()) for r in test.rows]
    ks = np.asarray(q.extra["k"])
    assert len(q) > 0
    base = candidate_mask(schema, q.batch)
    assert (ks >= 3).sum() > 100                             # larger known sets are mostly new
    for i, known in enumerate(q.batch.known_lists()):
        kset = set(known.tolist())
        assert len(kset) == ks[i]
        assert not any(kset <= r for r in seen)            # novel relation
        assert any(kset | {int(q.true[i])} <= r for r in map(lambda x: set(x.tolist()), test.rows))
        removed = set(np.flatnonzero(base[i] & ~q.candidates[i]).tolist())
        expected = {v for v in np.flatnonzero(base[i]) if v != q.true[i] and any(kset | {int(v)} <= r for r in everything)}
        assert removed == expected
    again = known_k_queries(splits, seed=3, k_max=17, samples=40)
    assert np.array_equal(again.batch.known, q.batch.known) and np.array_equal(again.true, q.true)
    keys = {(tuple(k.tolist()), int(t)) for k, t in zip(q.batch.known_lists(), q.true)}
    assert len(keys) == len(q)                               # no repeated sample
    assert all((ks == k).sum() <= 40 for k in q.ks)


# ---- query files ---------------------------------------------------------------------------------------

def test_query_file_ranks_with_filtered_out_and_qid_default(tmp_path):
    path = tmp_path / "q.jsonl"
    lines = [{"qid": 7, "known": [["class", "cup"]], "target_role": "location", "true_value": "sink"},
             {"known": [["class", "cup"], ["color", "red"], ["color", "blue"]], "target_role": "location",
              "true_value": "sink", "filtered_out": ["table"]},
             {"known": [["color", "red"]], "target_role": "color", "true_value": "blue"}]
    path.write_text("\n".join(json.dumps(d) for d in lines) + "\n")
    train = ds([pairs("class=cup color=red room=kitchen location=sink")], "train", "a")
    test = ds([pairs("class=bowl color=red room=bath location=shelf")], "test", "b")
    res = evaluate([ById], queries=path, train=train, test=test)
    score = res.get("by-id").runs[0].tasks["queries"]
    # by-id prefers higher ids: sink < shelf < table; color: red < blue < green (red is known)
    assert score.queries["qid"] == [7, 2, 3]
    assert score.queries["rank"] == [3.0, 2.0, 2.0]
    assert score.queries["n_candidates"] == [3, 2, 2]
    assert res.protocol["queries_file"] == str(path)
    assert "queries" in res.table() and "location" in res.per_role_table()


@pytest.mark.parametrize("line, error, text", [
    ('{"known": [["class", "cup"]], "target_role": "room"', DataFormatError, "not valid JSON"),
    ('{"known": [["class", "cupp"]], "target_role": "room", "true_value": "bath"}', QueryError, "'cup'"),
    ('{"known": [], "target_role": "weight", "true_value": "heavy"}', QueryError, "unknown role 'weight'"),
    ('{"known": [], "target_role": "room", "true_value": "attic"}', QueryError, "unknown value 'attic'"),
    ('{"known": [["room", "bath"]], "target_role": "room", "true_value": "bath"}', QueryError, "also"),
    ('{"known": [["room", "bath"], ["room", "kitchen"]], "target_role": "class", "true_value": "cup"}',
     QueryError, "single-valued"),
    ('{"known": [], "target_role": "room", "true_value": "bath", "filtered_out": ["bath"]}', QueryError,
     "filtered_out"),
    ('{"known": [], "target": "room", "true_value": "bath"}', DataFormatError, "unknown keys"),
])
def test_query_file_bad_line_names_its_line(tmp_path, line, error, text):
    path = tmp_path / "q.jsonl"
    good = '{"known": [["class", "cup"]], "target_role": "room", "true_value": "bath"}'
    path.write_text(f"{good}\n\n{line}\n")
    with pytest.raises(error) as e:
        read_query_file(path, SCHEMA)
    assert f"q.jsonl:3:" in str(e.value) and text in str(e.value)


def test_generated_queries_replay_through_a_query_file(tmp_path):
    full = Dataset.from_observations(SCHEMA, toy_rows(), name="toy")
    splits = Splits(*full.split(0), "seed")
    q = missing_one_queries(splits)
    write_query_file(tmp_path / "q.jsonl", q, SCHEMA)
    back = read_query_file(tmp_path / "q.jsonl", SCHEMA)
    assert np.array_equal(back.candidates, q.candidates) and np.array_equal(back.true, q.true)


# ---- data inputs ---------------------------------------------------------------------------------------

def test_split_files_sharing_an_object_name_it(tmp_path):
    rows = toy_rows(6)
    write_jsonl(tmp_path / "train.jsonl", rows[:9])
    write_jsonl(tmp_path / "test.jsonl", rows[8:])           # instance 8 belongs to object 2, as do 6 and 7
    with pytest.raises(DataFormatError, match="object '2'"):
        evaluate([ById], train=tmp_path / "train.jsonl", test=tmp_path / "test.jsonl", schema="infer")
    write_jsonl(tmp_path / "test.jsonl", rows[9:])
    res = evaluate([ById], train=tmp_path / "train.jsonl", test=tmp_path / "test.jsonl", schema="infer", seeds="0-1")
    assert res.splits[0]["train"] == 9 and res.splits[0]["valid"] == 0 and res.protocol["split"] == "files"


def test_not_applicable_and_failing_reasoners_are_reported_the_others_score(toy_file):
    res = evaluate([HouseholdOnly, Broken, ById, "no-such-reasoner"], data=toy_file, schema="infer", seeds=[0, 1])
    by = {r.name: r for r in res.reasoners}
    assert by["household-only"].status == "not applicable" and not by["household-only"].runs
    assert by["broken"].status == "failed" and "RuntimeError: boom" in by["broken"].error
    assert by["broken"].failed_seed == 0
    assert by["no-such-reasoner"].status == "unavailable"
    assert by["by-id"].ok and len(by["by-id"].runs) == 2
    table = res.table()
    assert "not applicable" in table and "failed" in table and "unavailable" in table
    assert "RuntimeError: boom" in res.report()
    js = {r["name"]: r for r in res.to_json()["reasoners"]}
    assert js["household-only"]["status"] == "not applicable" and js["broken"]["status"] == "failed"


def test_real_bayes_is_not_applicable_off_the_builtin_world(toy_file):
    res = evaluate(["bayes"], data=toy_file, schema="infer")
    assert res.get("bayes").status == "not applicable"


# ---- JSON ----------------------------------------------------------------------------------------------

def test_json_holds_every_query_rank_and_recomputes_the_mrr(toy_file, tmp_path):
    res = evaluate([ById, Uniform], task="missing-one,known-k,object-search", data=toy_file,
                   schema="infer", seeds="0-1", samples_per_k=20,
                   search_roles=("room", "location"))      # an inferred schema declares no search targets
    path = res.write_json(tmp_path / "r.json")
    data = json.loads(path.read_text())
    assert data["protocol"]["ties"].startswith("ties: realistic rank")
    for r in data["reasoners"]:
        for run, split in zip(r["runs"], data["splits"]):
            for task in ("missing-one", "known-k"):
                t = run["tasks"][task]
                q = t["queries"]
                assert len(q["rank"]) == len(q["qid"]) == len(q["target_role"]) == split["queries"][task]
                assert np.isclose(np.mean(1 / np.array(q["rank"])), t["overall"]["mrr"])
                for role, m in t["per_role"].items():
                    sel = [1 / x for x, tr in zip(q["rank"], q["target_role"]) if tr == role]
                    assert np.isclose(np.mean(sel), m["mrr"])
            search = run["tasks"]["object-search"]
            assert set(search["search"]) == ({"product", "joint"} if r["exact_joint"] else {"product"})
            own = np.array(search["queries"]["rank_own_product"])
            assert np.isclose(np.mean(own <= 1), search["search"]["product"]["hits@1"])
        mean = np.mean([run["tasks"]["missing-one"]["overall"]["mrr"] for run in r["runs"]])
        assert np.isclose(mean, res.get(r["name"]).metric("missing-one")[0])


def test_object_search_own_and_acceptable_pairs():
    test = ds([pairs("class=cup color=red room=kitchen location=sink"),
               pairs("class=cup color=red room=bath location=shelf"),
               pairs("class=bowl color=red room=bath location=table")], "test", "o")
    test.object_ids[:] = ["x", "x", "y"]                   # the two cups are one object in one state
    q = object_search_queries(Splits(test.subset([]), test.subset([]), test, "files"), ("room", "location"))
    n_loc = 3
    assert q.own.tolist() == [0 * n_loc + 0, 1 * n_loc + 1, 1 * n_loc + 2]
    assert [set(np.flatnonzero(a)) for a in q.acceptable] == [{0, 4}, {0, 4}, {5}]
    train = ds([pairs("class=cup color=red room=kitchen location=sink")], "train", "t")
    res = evaluate([ById, Uniform], task="object-search", train=train, test=test, search_roles=("room", "location"))
    byid = res.get("by-id").runs[0].tasks["object-search"]
    # by-id ranks the pair (bath, table) first, then (bath, shelf): flat order 5, 4, 3, 2, 1, 0
    assert byid.queries["rank_own_product"] == [6.0, 2.0, 1.0]
    assert byid.queries["rank_any_product"] == [2.0, 2.0, 1.0]
    assert byid.search["product"]["hits_any@2"] == 1.0 and np.isclose(byid.search["product"]["hits@1"], 1 / 3)
    uni = res.get("uniform").runs[0].tasks["object-search"]
    assert uni.queries["rank_own_joint"] == [3.5, 3.5, 3.5]         # 6 tied pairs: 1 + 5/2
    assert uni.queries["rank_any_joint"] == [3.0, 3.0, 3.5]         # 4 non-acceptable tied: 1 + 4/2


# ---- CLI ------------------------------------------------------------------------------------------------

def _cli(argv: list[str]) -> int:
    from linkkb.app.cli import main

    return main(argv)


def test_cli_end_to_end_with_inferred_schema(toy_file, tmp_path, capsys):
    out_json, plots = tmp_path / "r.json", tmp_path / "plots"
    rc = _cli(["evaluate", "--reasoners", "prior,cooccur,bayes", "--task", "all",
               "--seeds", "0-1", "--data", str(toy_file), "--schema", "infer", "--samples", "20",
               "--search-roles", "room,location",             # an inferred schema declares none
               "--json", str(out_json), "--plots", str(plots), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "realistic rank" in out and "filtered" in out and "MRR per target role" in out
    assert "k=1" in out and "Any@1" in out
    for name in ("prior", "cooccur"):
        assert any(line.startswith(name) for line in out.splitlines())
    data = json.loads(out_json.read_text())
    assert [r["status"] for r in data["reasoners"]][:2] == ["ok", "ok"]
    assert {p.name for p in plots.iterdir()} >= {"known_k.png", "per_role_mrr.png"}


def test_cli_rejects_bad_set_and_seeds():
    from linkkb.app.commands.evaluate import parse_sets

    assert parse_sets(["link-ae.epochs=3", "tucker.name=x"]) == {"link-ae": {"epochs": 3}, "tucker": {"name": "x"}}
    with pytest.raises(DataFormatError):
        parse_sets(["epochs=3"])
    assert parse_seeds("0-2,5") == [0, 1, 2, 5]
    with pytest.raises(DataFormatError):
        parse_seeds("a-b")


def test_fast_filtered_mask_equals_the_reference():
    from linkkb.reasoners.metrics import completions, filtered_mask, filtered_mask_fast, missing_one

    full = rich_dataset()
    train, valid, test = full.split(2)
    for part in (test, train):
        batch, true, _ = missing_one(part)
        cand = candidate_mask(full.schema, batch)
        ref = filtered_mask(batch, true, cand, completions(train, valid, test))
        assert np.array_equal(filtered_mask_fast(batch, true, cand, [train, valid, test]), ref)
    # duplicate observations and multi-valued roles
    rows = [pairs("class=cup color=red color=blue room=bath location=sink")] * 2 + \
        [pairs("class=cup color=red color=green room=bath location=sink"), pairs("class=cup color=red room=bath location=sink")]
    d = ds(rows, "test", "z")
    batch, true, _ = missing_one(d)
    cand = candidate_mask(SCHEMA, batch)
    ref = filtered_mask(batch, true, cand, completions(d))
    assert (cand & ~ref).sum() > 0
    assert np.array_equal(filtered_mask_fast(batch, true, cand, [d]), ref)


class Attentive(ById):
    """Stand-in for LINK-AE's attention(): uniform over the known positions."""

    name = "attentive"

    def attention(self, queries: QueryBatch) -> np.ndarray:
        valid = (queries.known >= 0).astype(float)
        return valid / valid.sum(1, keepdims=True)


def test_attention_is_aggregated_per_target_and_known_role(tmp_path):
    train = ds([pairs("class=cup color=red room=kitchen location=sink")], "train", "a")
    test = ds([pairs("class=bowl color=red color=blue room=bath location=shelf")], "test", "b")
    res = evaluate([Attentive], train=train, test=test, attention=True)
    att = res.get("attentive").runs[0].attention
    m = dict(zip(att["target_roles"], np.asarray(att["matrix"])))
    known = att["known_roles"]
    assert np.allclose(m["class"], [0, 0.5, 0.25, 0.25])          # knowns: red, blue, bath, shelf
    # two color queries (hide red, hide blue): knowns bowl, the other color, bath, shelf
    assert np.allclose(m["color"], [0.25, 0.25, 0.25, 0.25]) and known == list(SCHEMA.role_names)
    written = {p.name for p in res.plots(tmp_path)}
    assert {"per_role_mrr.png", "attention_attentive.png"} <= written


def test_linkkb_evaluate_is_a_lazy_export():
    import subprocess
    import sys

    code = "import sys, linkkb; f = linkkb.evaluate; print(f.__module__, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["linkkb.harness", "False"]


def test_evaluate_takes_one_config_object_and_keywords_replace_its_fields():
    from linkkb.reasoners.evaluation import EvalConfig

    config = EvalConfig(reasoners=["prior"], seeds=[0])
    assert EvalConfig.make(config, {"seeds": [1]}) == EvalConfig(reasoners=["prior"], seeds=[1])
    assert EvalConfig.make(["prior"], {"seeds": [0]}) == config        # a first argument names the reasoners
    with pytest.raises(TypeError, match="no option 'sead'"):
        EvalConfig.make(config, {"sead": 1})
    with pytest.raises(TypeError, match="reasoners twice"):
        EvalConfig.make(["prior"], {"reasoners": ["cooccur"]})
