"""Schema loading (Turtle, JSON, inferred), lookup with suggestions, types, Dataset and JSONL."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from linkkb.ontology import (DataFormatError, Dataset, Observation, Query, QueryError, Schema, SchemaError,
                             UnknownRoleError, UnknownValueError, check_disjoint, encode_queries, load_schema,
                             read_jsonl, write_jsonl)
from linkkb.ontology.types import Distribution, parse_pairs

WORKSHOP = Path(__file__).parent / "data" / "workshop.ttl"


@pytest.fixture(scope="module")
def link() -> Schema:
    return load_schema("link")


def test_link_schema_matches_the_paper(link: Schema) -> None:
    # class plus the paper's 15 property types with 200 properties
    assert link.n_roles == 16
    assert link.n_values - len(link.role("class").values) == 200
    assert len(link.role("location").values) == 117
    assert {r.name for r in link.roles if r.multi_valued} == {"color", "dimension", "physical_property", "shape"}
    assert {r.name for r in link.roles if r.mutable} == {"temperature", "fullness", "dampness", "cleanliness",
                                                          "room", "location"}
    # raw LINK field names map onto the schema's roles
    assert link.role("purity").name == "cleanliness"
    assert link.role("spatial_distribution").name == "fullness"
    assert link.role("specific_place").name == "location"


def test_locations_not_from_the_paper_are_marked() -> None:
    import rdflib

    g = rdflib.Graph().parse(Path(load_schema.__code__.co_filename).with_name("link.ttl"))
    lk = rdflib.Namespace("https://w3id.org/linkkb/ontology#")
    marked = {str(s).rsplit("/", 1)[-1] for s in g.subjects(lk.fromPaper, rdflib.Literal(False))}
    assert len(marked) == 105
    assert "in_bag" not in marked and "on_bookshelf" not in marked and "in_sink" in marked


def test_lookup_resolves_synonyms_and_suggests(link: Schema) -> None:
    assert link.canonical("dampness", "soaked") == ("dampness", "wet")
    assert link.canonical("Room", "Living Room") == ("room", "living_room")
    assert link.canonical("room", "child's room") == ("room", "childs_room")
    with pytest.raises(UnknownValueError, match="did you mean 'glass'"):
        link.value_id("material", "glas")
    with pytest.raises(UnknownRoleError, match="did you mean 'color'"):
        link.role_id("colr")


def test_value_ids_are_global_and_belong_to_one_role(link: Schema) -> None:
    a, b = link.value_id("price", "medium"), link.value_id("weight", "medium")
    assert a != b
    assert link.value_name(a) == ("price", "medium") and link.value_name(b) == ("weight", "medium")
    for r in range(link.n_roles):
        ids = np.arange(link.n_values)[link.role_slice(r)]
        assert (link.value_role[ids] == r).all()


def test_bins_follow_the_strict_rule(link: Schema) -> None:
    t = link.role("temperature")
    lo, hi = t.bins.edges
    assert t.bin(lo - 0.01) == "cold" and t.bin(lo) == "room_temperature" and t.bin(hi) == "hot"
    with pytest.raises(SchemaError):
        link.role("class").bin(3.0)


def test_second_domain_schema_goes_through_the_same_paths(tmp_path: Path) -> None:
    ws = load_schema(WORKSHOP)
    assert ws.name == "workshop" and ws.role_names == ("tool", "drive", "finish", "state", "place")
    assert ws.role("coating").name == "finish" and ws.role("finish").multi_valued
    assert ws.canonical("tool", "driver") == ("tool", "screwdriver")
    assert ws.canonical("place", "charging dock") == ("place", "charging_dock")
    with pytest.raises(UnknownValueError, match="did you mean 'hammer'"):
        ws.value_id("tool", "hamer")
    # JSON round trip gives the same schema (same fingerprint)
    path = tmp_path / "ws.json"
    path.write_text(json.dumps(ws.to_dict()))
    assert load_schema(path) == ws
    obs = [Observation.make({"tool": "drill", "drive": "electric", "finish": ["chrome", "rubber_grip"],
                             "place": "charging_dock"}, object_id=i // 2) for i in range(10)]
    ds = Dataset.from_observations(ws, obs)
    assert len(ds) == 10 and ds.pair_count() == 50


def test_schema_infer_marks_repeated_roles_multi_valued() -> None:
    s = Schema.infer([[("kind", "a"), ("tag", "x"), ("tag", "y")], [("kind", "b"), ("tag", "x")]])
    assert s.role_names == ("kind", "tag")
    assert s.role("tag").multi_valued and not s.role("kind").multi_valued
    assert s.role("kind").values == ("a", "b")


def test_bad_schema_choices_are_clear(tmp_path: Path) -> None:
    with pytest.raises(SchemaError, match="unknown schema 'lnk'"):
        load_schema("lnk")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(SchemaError, match="not valid JSON"):
        load_schema(bad)
    with pytest.raises(SchemaError, match="missing or wrong field"):
        Schema.from_dict({"roles": [{"values": ["a"]}]})


def test_query_and_pairs_parsing() -> None:
    assert parse_pairs("class=cup material=glass room='living room'") == [
        ("class", "cup"), ("material", "glass"), ("room", "living room")]
    q = Query.make({"class": "cup", "color": ["red", "blue"]}, target="location")
    assert q.known == (("class", "cup"), ("color", "red"), ("color", "blue")) and q.target == "location"
    soft = Query.make({"class": "cup", "material": {"glass": 3, "plastic": 1}}, target="room")
    alts = soft.alternatives()
    assert [round(w, 2) for w, _ in alts] == [0.75, 0.25] and not soft.hard
    with pytest.raises(QueryError, match="role=value"):
        parse_pairs("class cup")


def test_encode_queries_rejects_a_known_single_valued_target(link: Schema) -> None:
    batch = encode_queries(link, [Query.make("class=cup color=red", "color"), Query.make("", "room")])
    assert batch.known.shape == (2, 2) and (batch.known[1] == -1).all()   # multi-valued target may be known
    with pytest.raises(QueryError, match="also among the known"):
        encode_queries(link, [Query.make("class=cup room=kitchen", "room")])
    with pytest.raises(UnknownValueError):
        encode_queries(link, [Query.make("class=cupp", "room")])


def test_distribution_sorted_and_indexable() -> None:
    d = Distribution.from_scores(["room"], ["kitchen", "garage", "study"], np.array([0.2, 0.5, 0.3]))
    assert d.best == "garage" and d.top(2) == [("garage", 0.5), ("study", 0.3)]
    assert d["kitchen"] == pytest.approx(0.2)
    assert "garage" in d.table()


def test_object_level_split_is_disjoint_seeded_and_70_15_15(link: Schema) -> None:
    obs = [Observation.make({"class": "cup", "room": "kitchen"}, object_id=i // 5, instance_id=i) for i in range(500)]
    ds = Dataset.from_observations(link, obs)
    train, valid, test = ds.split(seed=3)
    assert (len(train), len(valid), len(test)) == (350, 75, 75)
    check_disjoint({"train": train, "valid": valid, "test": test})
    again = ds.split(seed=3)
    assert list(again[2].instance_ids) == list(test.instance_ids)
    assert list(ds.split(seed=4)[2].instance_ids) != list(test.instance_ids)
    with pytest.raises(DataFormatError, match="object '0' is in both"):
        check_disjoint({"train": train.subset([0]), "test": ds.subset([1])})


def test_jsonl_roundtrip_and_bad_line(tmp_path: Path) -> None:
    obs = [Observation.make({"class": "cup", "color": ["clear", "blue"]}, object_id=17, instance_id=301,
                            time="2026-12-12T10:00:00Z")]
    p = tmp_path / "d.jsonl"
    write_jsonl(p, obs)
    assert read_jsonl(p) == [Observation((("class", "cup"), ("color", "clear"), ("color", "blue")), "17", "301",
                                         "2026-12-12T10:00:00Z")]
    p.write_text(p.read_text() + '{"object_id": 2, "properties": [["class"]]}\n')
    with pytest.raises(DataFormatError, match=r"d.jsonl:2: malformed"):
        read_jsonl(p)
