"""Small promises of the interfaces: the Python API raises the project's own errors (not a bare
TypeError) for None and wrong types; a writer's lock names the command that holds it; error
messages cite only files that exist in the project."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import DataFormatError, LinkKBError, Observation, write_jsonl

from servers import free_port, stop, wait_for_port

ROOT = Path(__file__).resolve().parents[1]
LINKKB = [sys.executable, "-m", "linkkb.app.cli"]


@pytest.fixture(scope="module")
def kb() -> KnowledgeBase:
    kb = KnowledgeBase("link")
    kb.observe([{"class": "cup", "room": "kitchen"}], object_id=1)
    return kb


CALLS = {
    "observe(None)": lambda kb: kb.observe(None),
    "observe(42)": lambda kb: kb.observe(42),
    "observe([None])": lambda kb: kb.observe([None]),
    "observe({'class': None})": lambda kb: kb.observe({"class": None}),
    "observe({1: 'cup'})": lambda kb: kb.observe({1: "cup"}),
    "observe_readings(None, [])": lambda kb: kb.observe_readings(None, []),
    "ask(None)": lambda kb: kb.ask(None, target="room", reasoner="prior"),
    "ask(target=42)": lambda kb: kb.ask({"class": "cup"}, target=42, reasoner="prior"),
    "ask(reasoner=3)": lambda kb: kb.ask({"class": "cup"}, target="room", reasoner=3),
    "ask_many(None)": lambda kb: kb.ask_many(None, reasoner="prior"),
    "ask_many([None])": lambda kb: kb.ask_many([None], reasoner="prior"),
    "train(seed=None)": lambda kb: kb.train("prior", seed=None),       # train(None) is the default: auto
    "train(['prior'])": lambda kb: kb.train(["prior"]),
    "train(42)": lambda kb: kb.train(42),
    "import_file(None)": lambda kb: kb.import_file(None),
    "import_file([42])": lambda kb: kb.import_file([42]),
    "export(None)": lambda kb: kb.export(None),
    "sparql(None)": lambda kb: kb.sparql(None),
    "retract(None)": lambda kb: kb.retract(None),
    "infer(roles=42)": lambda kb: kb.infer(roles=42, reasoner="prior"),
    "infer(objects=42)": lambda kb: kb.infer(objects=42, reasoner="prior"),
    "search(None)": lambda kb: kb.search(None, reasoner="prior"),
    "current(1, None)": lambda kb: kb.current(1, None),
    "observe_change(1, None)": lambda kb: kb.observe_change(1, None),
    "use(None)": lambda kb: kb.use(None),
    "next_best_observation(actions=None)": lambda kb: kb.next_best_observation({"class": "cup"}, "room", None,
                                                                                reasoner="prior"),
    "KnowledgeBase(42)": lambda kb: KnowledgeBase(42),
    "KnowledgeBase(store=42)": lambda kb: KnowledgeBase("link", store=42),
    "KnowledgeBase(path=42)": lambda kb: KnowledgeBase("link", path=42),
}


@pytest.mark.parametrize("call", list(CALLS))
def test_none_and_wrong_types_raise_the_projects_own_errors(kb, call):
    with pytest.raises(LinkKBError):
        CALLS[call](kb)


def test_observe_none_names_what_it_takes(kb):
    with pytest.raises(DataFormatError, match="observe takes an Observation, a dict of role -> value"):
        kb.observe(None)


def test_a_writer_is_told_the_server_that_owns_the_folder(tmp_path):
    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe([{"class": "cup", "room": "kitchen"}])
    write_jsonl(tmp_path / "more.jsonl", [Observation.make({"class": "cup"}, object_id="b")])
    port = free_port()
    serve = subprocess.Popen(LINKKB + ["serve", "--quiet", "--kb", str(folder), "--port", str(port), "--reasoner", "prior"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_for_port(port, serve, "linkkb serve", timeout=120)
        out = subprocess.run(LINKKB + ["import", str(tmp_path / "more.jsonl"), "--kb", str(folder),
                                       "--lock-timeout", "0.2"], capture_output=True, text=True, timeout=120)
    finally:
        stop(serve)
    assert out.returncode == 2
    assert f"served by linkkb serve (pid {serve.pid}) at http://127.0.0.1:{port}" in out.stderr.splitlines()[-1], \
        out.stderr


def test_error_messages_cite_files_that_exist():
    cited = set()
    for package in ("kb", "reasoners", "ontology", "adapters"):
        for path in (ROOT / package).rglob("*.py"):
            cited |= set(re.findall(r"\b((?:docs/)?[\w./-]+\.md)\b", path.read_text(encoding="utf-8")))
    assert cited
    missing = sorted(c for c in cited if not (ROOT / c).exists())
    assert missing == []


def test_an_rdf_file_without_observations_says_what_an_observation_looks_like(tmp_path):
    (tmp_path / "x.ttl").write_text("<urn:a> <urn:b> <urn:c> .\n")
    with pytest.raises(DataFormatError, match="a <https://w3id.org/linkkb/ontology#Observation>"):
        KnowledgeBase("link").import_file(tmp_path / "x.ttl")


def test_a_waiting_writer_is_told_the_commands_of_the_readers(tmp_path):
    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe([{"class": "cup", "room": "kitchen", "material": "glass"}] * 40)
    write_jsonl(tmp_path / "more.jsonl", [Observation.make({"class": "cup"}, object_id="b")])
    slow = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l }"   # holds the folder
    reader = subprocess.Popen(LINKKB + ["sparql", slow, "--kb", str(folder), "--timeout", "60"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(200):                 # until the reader holds the folder (or is gone)
            out = subprocess.run(LINKKB + ["import", str(tmp_path / "more.jsonl"), "--kb", str(folder),
                                           "--lock-timeout", "0.1"], capture_output=True, text=True, timeout=120)
            if out.returncode == 2 or reader.poll() is not None:
                break                        # (an import that got in first changes nothing the next time)
    finally:
        reader.kill()
        reader.wait(timeout=30)
    assert out.returncode == 2, out.stderr
    assert f"in use (read by pid {reader.pid}: linkkb sparql)" in out.stderr, out.stderr
