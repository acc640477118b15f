"""The raw LINK pickle: the paper's conversion, unknown keys, and safe loading (nothing runs)."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.io.link_pickle import read_link_pickle
from linkkb.ontology import DataFormatError, UnknownValueError
from linkkb.io.sources import load_observations


def link_data(classes=("cup", "bowl", "pan"), rooms=("kitchen", "dining_room", "garage")):
    """Three objects, five situated instances, in the raw public format."""
    objects = {
        i: {"id": i, "class": c, "name": f"object {i}", "price": p, "weight": w, "size": s,
            "material": "glass" if c != "pan" else "metal", "color": ["clear", "blue", "clear"] if i == 0 else "black",
            "transparency": "transparent" if c != "pan" else "opaque", "dimension": ["small"],
            "physical_property": ["fragile", "hard"], "shape": ["hollow"], "image": "x.jpg"}
        for i, (c, p, w, s) in enumerate(zip(classes, (1.0, 5.0, 20.0), (0.1, 0.5, 2.0),
                                              ([1, 1, 1], [2, 2, 2], [3, 3, 3])))}
    instances = {
        10: {"id": 0, "iid": 10, "room": rooms[0], "specific_place": "in_sink", "purity": "dirty", "dampness": "wet",
             "spatial_distribution": "empty", "temperature": "room_temperature", "state_description": "a used cup"},
        11: {"id": 0, "iid": 11, "room": rooms[0], "specific_place": "in_cabinet", "purity": "clean", "dampness": "dry",
             "temperature": "room_temperature", "state_description": "", "mood": "happy"},
        12: {"id": 1, "iid": 12, "room": rooms[1], "specific_place": "on_dining_table", "purity": "clean",
             "dampness": "dry", "temperature": "hot"},
        13: {"id": 2, "iid": 13, "room": rooms[2], "specific_place": "on_garage_shelf", "purity": "normal",
             "dampness": "dry", "temperature": "cold"},
        14: {"id": 2, "iid": 14, "room": rooms[0], "specific_place": "on_stove", "purity": "dirty",
             "dampness": "dry", "temperature": "hot"},
    }
    return objects, instances


def write(path, data) -> str:
    path.write_bytes(pickle.dumps(data))
    return str(path)


def test_conversion_as_the_paper(tmp_path):
    obs, unknown = read_link_pickle(write(tmp_path / "object_data.pkl", link_data()))
    assert unknown == {"mood"}
    assert len(obs) == 5
    by_iid = {o.instance_id: o for o in obs}
    cup = by_iid["10"]
    assert cup.object_id == "0"
    d = cup.as_dict()
    assert d["cleanliness"] == ["dirty"] and d["fullness"] == ["empty"] and d["location"] == ["in_sink"]
    assert d["color"] == ["clear", "blue"]                                  # duplicates collapse
    assert "name" not in d and "state_description" not in d and "image" not in d and "id" not in d
    # price bins by the 33rd/66th percentile over all situated instances (numpy linear), strict <
    prices = [1.0, 1.0, 5.0, 20.0, 20.0]
    p33, p66 = np.percentile(prices, [33, 66])
    expect = {p: ("cheap" if p < p33 else "medium" if p < p66 else "expensive") for p in prices}
    assert by_iid["10"].values("price") == [expect[1.0]] and by_iid["13"].values("price") == [expect[20.0]]
    assert by_iid["12"].values("price") == [expect[5.0]]
    sizes = [1.0, 1.0, 8.0, 27.0, 27.0]                                    # size = x*y*z
    s33, s66 = np.percentile(sizes, [33, 66])
    assert by_iid["12"].values("size") == ["small" if 8 < s33 else "medium" if 8 < s66 else "large"]
    assert {o.values("weight")[0] for o in obs} <= {"light", "medium", "heavy"}


def test_link_schema_accepts_raw_names(tmp_path):
    path = write(tmp_path / "object_data.pkl", link_data())
    with pytest.warns(UserWarning, match="mood"):
        schema, obs = load_observations([path], "link")
    assert len(obs) == 5 and all(schema.role_id(r) >= 0 for o in obs for r, _ in o.pairs)
    kb = KnowledgeBase("link")
    with pytest.warns(UserWarning):
        assert kb.import_file(path) == 5
    assert kb.stats().objects == 3


def test_other_vocabulary_needs_infer_and_lists_all_unknown(tmp_path):
    path = write(tmp_path / "other.pkl", link_data(classes=("teapot", "vase", "pan"),
                                                     rooms=("kitchen", "attic", "cellar")))
    with pytest.warns(UserWarning):
        with pytest.raises(UnknownValueError) as err:
            load_observations([path], "link")
    for name in ("teapot", "vase", "attic", "cellar"):
        assert name in str(err.value)
    kb = KnowledgeBase(store="oxigraph")
    with pytest.warns(UserWarning):
        assert kb.import_file(path, schema="infer") == 5
    assert kb.schema.name == "inferred" and "teapot" in kb.schema.role("class").values
    assert set(kb.schema.role_names) >= {"cleanliness", "fullness", "location"}


class Hostile:
    def __reduce__(self):
        return (os.system, (f"touch {Hostile.marker}",))


def test_hostile_pickle_is_refused_and_nothing_runs(tmp_path):
    Hostile.marker = tmp_path / "pwned"
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps(({0: Hostile()}, {})))
    with pytest.raises(DataFormatError, match="refusing to load global"):
        read_link_pickle(path)
    assert not Hostile.marker.exists()
    # the same pickle really would run the command with the plain unpickler
    path2 = tmp_path / "evil2.pkl"
    path2.write_bytes(pickle.dumps(Hostile()))
    assert b"system" in path2.read_bytes()


def test_malformed_pickles(tmp_path):
    with pytest.raises(DataFormatError, match="tuple"):
        read_link_pickle(write(tmp_path / "a.pkl", [1, 2]))
    (tmp_path / "b.pkl").write_bytes(b"not a pickle at all")
    with pytest.raises(DataFormatError):
        read_link_pickle(tmp_path / "b.pkl")
    objects, instances = link_data()
    instances[99] = {"id": 42, "room": "kitchen"}
    with pytest.raises(DataFormatError, match="object 42"):
        read_link_pickle(write(tmp_path / "c.pkl", (objects, instances)))


def test_cli_import_pickle_infer_and_refusal(tmp_path):
    import subprocess
    import sys

    path = write(tmp_path / "other.pkl", link_data(classes=("teapot", "vase", "pan"), rooms=("kitchen", "attic", "cellar")))
    cli = [sys.executable, "-m", "linkkb.app.cli", "import", path]
    refused = subprocess.run(cli + ["--kb", str(tmp_path / "a")], capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2
    # the first bad observation is named (the import stops there, nothing written), and the keys the
    # LINK loader does not know are reported
    assert "observation 1: unknown value 'teapot' for role 'class'" in refused.stderr and "mood" in refused.stderr
    ok = subprocess.run(cli + ["--schema", "infer", "--kb", str(tmp_path / "b")], capture_output=True, text=True,
                        timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert "inferred" in ok.stderr and " 5 " in ok.stdout
