"""The one import path (kb/io/ingest.py) from each entry point (Python API, ``linkkb import``, ``POST
/observations`` of a real ``linkkb serve``) and with each writer (staged swap on disk, fresh in-memory
store, one transaction): the same validation, idempotence and all-or-nothing behaviour."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import httpx
import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.io import ingest
from linkkb.facts.dataset import read_dataset
from linkkb.ontology import DataFormatError, Observation, UnknownValueError, write_jsonl
from linkkb.io.sources import builtin_observations

LINKKB = [sys.executable, "-m", "linkkb.app.cli"]


def _files(tmp_path: Path, n: int = 300) -> tuple[Path, Path]:
    """A good file of ``n`` observations, and the same with a misspelt value on line n // 2."""
    good, bad = tmp_path / "good.jsonl", tmp_path / "bad.jsonl"
    write_jsonl(good, builtin_observations()[:n])
    lines = good.read_text().splitlines()
    d = json.loads(lines[n // 2 - 1])
    d["properties"] = [["class", "cupp"]] + d["properties"][1:]
    lines[n // 2 - 1] = json.dumps(d)
    bad.write_text("\n".join(lines) + "\n")
    return good, bad


def _iris(folder: Path) -> set[str]:
    with KnowledgeBase(path=folder, read_only=True) as kb:
        return {o.iri for o in kb.observations()}


@pytest.fixture(params=["staged", "transaction"])
def writer(request, monkeypatch) -> str:
    """The two writers of an on-disk KB: small writes are one transaction, big ones staged (the
    threshold is lowered so that small files take the staged path too)."""
    monkeypatch.setattr(ingest, "STAGE_MIN", 1 if request.param == "staged" else 10**9)
    return request.param


def test_python_api_import_is_idempotent_and_all_or_nothing(tmp_path, writer):
    good, bad = _files(tmp_path)
    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe({"class": "cup"}, object_id="first")
        with pytest.raises(UnknownValueError, match=rf"{bad}:150: .*did you mean 'cup'"):
            kb.import_file(bad)
        assert len(kb) == 1
        r = kb.import_file(good)
        assert (int(r), r.skipped) == (300, 0) and len(kb) == 301
        r = kb.import_file(good)
        assert (int(r), r.skipped) == (0, 300) and len(kb) == 301
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]     # no staging folder left
    assert len(_iris(folder)) == 301


def test_observe_of_many_takes_the_same_path_and_refuses_known_iris(tmp_path, writer):
    obs = builtin_observations()[:200]
    with KnowledgeBase("link", path=tmp_path / "kb") as kb:
        nodes = kb.observe(obs, source="s")
        assert len(nodes) == 200 == len(kb)
        again = [Observation(o.pairs, o.object_id, o.instance_id, o.time, o.source, nodes[0]) for o in obs[:2]]
        with pytest.raises(DataFormatError, match="twice"):
            kb.observe(again)
        with pytest.raises(DataFormatError, match="already in the KB"):
            kb.observe(again[:1])
        assert len(kb) == 200


def test_the_writers_store_the_same_facts(tmp_path, monkeypatch):
    obs = builtin_observations()[:300]
    write_jsonl(tmp_path / "w.jsonl", obs)
    facts = {}
    for name, stage_min, path in (("staged", 1, tmp_path / "a"), ("transaction", 10**9, tmp_path / "b"),
                                  ("fresh", 1, None)):
        monkeypatch.setattr(ingest, "STAGE_MIN", stage_min)
        kb = KnowledgeBase("link", path=path)
        kb.import_file(tmp_path / "w.jsonl")
        rows = read_dataset(kb.facts)
        assert len(rows) == 300 and rows.rows[0].dtype == np.int64
        facts[name] = (sorted(o.iri for o in kb.observations()), kb.stats().observed_triples)
        kb.close()
    assert facts["staged"] == facts["transaction"] == facts["fresh"]


def test_every_store_kind_rolls_back_a_bad_row(store_kind):
    kb = KnowledgeBase("link", store=store_kind)
    kb.observe({"class": "cup"}, object_id="first")
    before = kb.stats().triples
    rows = [Observation.make({"class": "cup", "material": "glass"}, object_id=i) for i in range(2000)]
    rows.append(Observation.make({"class": "cup", "material": "glas"}, object_id="bad"))
    with pytest.raises(UnknownValueError, match="observation 2001 .*glass"):
        kb.observe(rows)
    assert kb.stats().triples == before and len(kb) == 1


def test_an_interrupt_while_reading_rolls_the_import_back(tmp_path, writer):
    kb = KnowledgeBase("link", path=tmp_path / "kb")
    kb.observe({"class": "cup"}, object_id="first")

    def rows():
        for i in range(3000):
            yield f"row {i}", Observation.make({"class": "cup", "material": "glass"}, object_id=i)
        raise KeyboardInterrupt                      # as Ctrl-C would, inside the reading of the input

    with pytest.raises(KeyboardInterrupt):
        ingest.ingest(kb.facts, rows(), "s")
    assert len(kb) == 1
    kb.close()
    assert not [p for p in (tmp_path / "kb").iterdir() if p.name.startswith(".")]


def test_cli_import_is_idempotent_and_all_or_nothing(tmp_path):
    good, bad = _files(tmp_path)
    folder = tmp_path / "kb"
    out = subprocess.run(LINKKB + ["import", str(bad), "--kb", str(folder)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2 and f"{bad}:150:" in out.stderr and "did you mean 'cup'" in out.stderr
    assert not folder.exists()
    for added, skipped in ((300, 0), (0, 300)):
        out = subprocess.run(LINKKB + ["import", str(good), "--kb", str(folder)], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        row = out.stdout.splitlines()[2].split()
        assert (int(row[0]), int(row[1])) == (added, skipped), out.stdout
    assert len(_iris(folder)) == 300


def test_http_post_observations_is_validated_and_all_or_nothing(tmp_path):
    from servers import AUTH, TOKEN, serve_folder

    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe({"class": "cup"}, object_id="first")
    with serve_folder(folder, "--token", TOKEN, "--reasoner", "cooccur") as (base, _):
        with httpx.Client(base_url=base, headers=AUTH, timeout=60) as client:
            good = [{"properties": [["class", "bowl"]], "object_id": f"o{i}", "iri": f"urn:linkkb:obs:h{i}"}
                    for i in range(50)]
            bad = good[:10] + [{"properties": [["class", "bowll"]], "object_id": "x"}]
            r = client.post("/observations", json={"observations": bad})
            assert r.status_code == 422 and "bowl" in r.text and "observation 11" in r.text
            r = client.post("/observations", json={"observations": good})
            assert r.status_code == 201 and r.json()["added"] == 50
            r = client.post("/observations", json={"observations": good[:1]})
            assert r.status_code == 422 and "already in the KB" in r.text
            assert client.get("/observations").json()["total"] == 51
    assert len(_iris(folder)) == 51


def test_located_names_file_and_line(tmp_path):
    p = tmp_path / "x.jsonl"
    p.write_text('{"properties": [["class", "cup"]]}\n\n{"properties": 3}\n')
    it = ingest.located([p])
    assert next(it)[0] == f"{p}:1"
    with pytest.raises(DataFormatError, match=rf"{p}:3: malformed"):
        next(it)
