"""Every command that reads or writes a KB takes the same store options, and a remote store works
without a KB folder: import -> train -> ask -> infer -> export (and stats, sparql, evaluate, serve)
against a real ``oxigraph serve`` on loopback, the models kept in the store's folder under the
data home ($XDG_DATA_HOME/linkkb/remote/...)."""

from __future__ import annotations

import argparse
import importlib
import json
import re
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from linkkb.app.cli import main
from linkkb.store.folder import remote_folder
from linkkb.ontology import Observation, write_jsonl

from servers import free_port, oxigraph_serve, stop, wait_for_port

KB_COMMANDS = ["import", "export", "stats", "sparql", "train", "ask", "infer", "evaluate", "serve"]
STORE_OPTIONS = {"--kb", "--store", "--endpoint", "--update-endpoint", "--gsp-endpoint", "--lock-timeout"}


def test_every_kb_command_takes_the_same_store_options():
    for name in KB_COMMANDS:
        module = importlib.import_module(f"linkkb.app.commands.{name.replace('import', 'import_')}")
        parser = argparse.ArgumentParser(prog=f"linkkb {name}")
        module.add_arguments(parser)
        shown = set(re.findall(r"--[a-z-]+", parser.format_help()))
        assert STORE_OPTIONS <= shown, (name, STORE_OPTIONS - shown)


def tools() -> list[Observation]:
    """The place follows the tool; every third observation has no place (for infer to fill in)."""
    out = []
    for i in range(60):
        tool = ["drill", "hammer", "saw", "wrench"][(i // 2) % 4]
        place = {"drill": "dock", "hammer": "pegboard", "saw": "pegboard", "wrench": "toolbox"}[tool]
        pairs = {"tool": tool, "state": "ok" if i % 3 else "worn", **({"place": place} if i % 3 else {})}
        out.append(Observation.make(pairs, object_id=f"o{i // 2}", instance_id=f"i{i}"))
    return out


@pytest.fixture
def server(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("LINKKB_HOME", raising=False)
    with oxigraph_serve(tmp_path / "oxigraph") as base:
        yield base


def _count(base: str, pattern: str) -> int:
    r = httpx.post(base + "/query", data={"query": f"SELECT (COUNT(*) AS ?n) WHERE {{ {pattern} }}"},
                   headers={"Accept": "application/sparql-results+json"}, timeout=30)
    return int(r.json()["results"]["bindings"][0]["n"]["value"])


def test_import_train_ask_infer_export_on_a_remote_store_without_a_folder(server, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    remote = ["--store", "sparql", "--endpoint", server + "/query", "--gsp-endpoint", server + "/store"]
    write_jsonl(tmp_path / "tools.jsonl", tools())
    assert main(["import", str(tmp_path / "tools.jsonl"), "--schema", "infer", *remote]) == 0
    assert _count(server, "GRAPH <urn:linkkb:observed> { ?s a <https://w3id.org/linkkb/ontology#Observation> }") == 60

    assert main(["train", "--reasoner", "cooccur", "--no-progress", *remote]) == 0
    folder = remote_folder(server + "/query")
    assert str(folder).startswith(str(tmp_path / "xdg" / "linkkb" / "remote"))
    assert (folder / "models" / "cooccur" / "weights.safetensors").exists()
    capsys.readouterr()

    assert main(["ask", "tool=saw", "--target", "place", "--reasoner", "cooccur", "--json", *remote]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out.strip().splitlines()[-1])["values"][0] == "pegboard"
    assert "training" not in cap.err                                     # the stored model answered

    assert main(["infer", "--roles", "place", "--reasoner", "cooccur", "--top", "2", *remote]) == 0
    predicted = _count(server, "GRAPH <urn:linkkb:predicted> { ?p a <https://w3id.org/linkkb/ontology#Prediction> }")
    assert predicted == 2 * 10                                           # 10 objects whose latest lacks a place

    assert main(["export", str(tmp_path / "out.nq"), *remote]) == 0
    text = (tmp_path / "out.nq").read_text()
    assert text.count("<urn:linkkb:predicted> .") > 0 and text.count("<urn:linkkb:observed> .") > 0

    capsys.readouterr()
    assert main(["stats", *remote]) == 0
    assert re.search(r"predictions +20\b", capsys.readouterr().out)
    assert main(["sparql", "SELECT (COUNT(?s) AS ?n) WHERE { ?s a lk:Observation }", *remote]) == 0
    assert "60" in capsys.readouterr().out
    assert main(["evaluate", "--reasoners", "cooccur", "--quiet", *remote]) == 0
    assert "cooccur" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.nq", "oxigraph", "tools.jsonl", "xdg"]   # no KB folder


def test_serve_on_a_remote_store_answers_with_its_stored_model(server, tmp_path, capsys):
    remote = ["--store", "sparql", "--endpoint", server + "/query", "--gsp-endpoint", server + "/store"]
    write_jsonl(tmp_path / "tools.jsonl", tools())
    assert main(["import", str(tmp_path / "tools.jsonl"), "--schema", "infer", *remote]) == 0
    assert main(["train", "--reasoner", "cooccur", "--no-progress", *remote]) == 0
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "linkkb.app.cli", "serve", "--quiet", "--port", str(port),
                             "--reasoner", "cooccur", *remote], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_for_port(port, proc, "linkkb serve", timeout=120)
        r = httpx.post(f"http://127.0.0.1:{port}/ask", json={"known": {"tool": "saw"}, "target": "place"}, timeout=60)
    finally:
        stop(proc)
    assert r.status_code == 200, r.text
    assert r.json()["values"][0] == "pegboard"


def test_a_remote_store_with_a_kb_folder_keeps_the_models_there(server, tmp_path, capsys):
    remote = ["--store", "sparql", "--endpoint", server + "/query"]
    write_jsonl(tmp_path / "tools.jsonl", tools())
    folder = tmp_path / "robot1"
    assert main(["import", str(tmp_path / "tools.jsonl"), "--schema", "infer", "--kb", str(folder), *remote]) == 0
    assert main(["train", "--reasoner", "cooccur", "--no-progress", "--kb", str(folder), *remote]) == 0
    assert (folder / "models" / "cooccur").is_dir() and not (folder / "oxigraph").exists()
    assert not remote_folder(server + "/query").exists()


STREAMER = """
import sys, time
from linkkb.store.remote import SparqlStore

def blocks():
    for i in range(200000):
        if i == 100000:
            print("half sent", flush=True)
            time.sleep(600)
        yield f"<urn:x:{i}> <urn:p> <urn:y:{i}> <urn:linkkb:observed> .\\n"

SparqlStore(sys.argv[1] + "/query", gsp=sys.argv[1] + "/store").add_nquads(blocks())
"""


def test_a_streamed_import_killed_half_way_leaves_the_remote_store_unchanged(server):
    proc = subprocess.Popen([sys.executable, "-c", STREAMER, server], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == "half sent\n"      # over 4 MB already sent in the one POST
        proc.kill()
        proc.wait(timeout=30)
    finally:
        proc.stdout.close()
    assert _count(server, "GRAPH ?g { ?s ?p ?o }") == 0
