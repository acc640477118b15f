"""Every bad input the KB-folder issue listed ends in ONE line naming the problem (with the nearest
valid choice where there is one), exit code 2, and nothing changed; and read-only SPARQL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from linkkb.app.cli import main
from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import DataFormatError, Observation, QueryError, write_jsonl

LINKKB = [sys.executable, "-m", "linkkb.app.cli"]


@pytest.fixture
def kbdir(tmp_path) -> Path:
    with KnowledgeBase("link", path=tmp_path / "kb") as kb:
        kb.observe([Observation.make({"class": c, "material": m, "room": r}, object_id=i)
                    for i, (c, m, r) in enumerate([("cup", "glass", "kitchen"), ("bowl", "glass", "kitchen"),
                                                   ("sponge", "foam", "bathroom")] * 3)])
    return tmp_path / "kb"


def _state(folder: Path) -> tuple:
    with KnowledgeBase(path=folder, read_only=True) as kb:
        return kb.data_version, sorted(kb.store.query("SELECT ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } }").tuples())


def _line(p: Path, text: str | bytes) -> Path:
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


BAD_FILES = {
    "binary.jsonl": (b"\xff\xfe\x00\x01binary\n", "binary.jsonl:1: not UTF-8 text"),
    "latin1.jsonl": ('{"properties": [["class", "caf\xe9"]]}\n'.encode("latin-1"), "latin1.jsonl:1: not UTF-8 text"),
    "source.jsonl": ('{"object_id": 1, "properties": [["class", "cup"]], "source": {}}\n',
                     "'source' must be a string, not dict {}"),
    "dictid.jsonl": ('{"object_id": {"a": 1}, "properties": [["class", "cup"]]}\n',
                     "'object_id' must be a string or an integer, not dict"),
    "nanid.jsonl": ('{"object_id": NaN, "properties": [["class", "cup"]]}\n',
                    "'object_id' must be a string or an integer, not nan"),
    "null.jsonl": ('{"object_id": 1, "properties": [["class", null]]}\n', "value of 'class' must be a string"),
    "true.jsonl": ('{"object_id": 1, "properties": [["class", "cup"], ["color", true]]}\n',
                   "value of 'color' must be a string (or a number for a reading), not true"),
    "typo.jsonl": ('{"object_id": 1, "properties": [["class", "cup"], ["material", "glas"]]}\n',
                   "did you mean 'glass'"),
    "no-observations.ttl": ("@prefix ex: <http://ex/> . ex:a ex:b ex:c .\n", "no linkkb observations"),
}


@pytest.mark.parametrize("name,schema", [(n, None) for n in BAD_FILES] +
                         [(n, "infer") for n in BAD_FILES if n != "typo.jsonl"])   # inferred, 'glas' is a value
def test_bad_files_into_a_new_and_an_existing_kb(tmp_path, kbdir, capsys, name, schema):
    content, message = BAD_FILES[name]
    path = _line(tmp_path / name, content)
    extra = ["--schema", schema] if schema else []
    assert main(["import", str(path), "--kb", str(tmp_path / "new"), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("error: ")
    assert not (tmp_path / "new").exists()                        # a failed first import leaves no folder
    if schema is None:
        before = _state(kbdir)
        assert main(["import", str(path), "--kb", str(kbdir)]) == 2
        assert message in capsys.readouterr().err
        assert _state(kbdir) == before


def test_a_directory_as_data_and_an_unwritable_export(tmp_path, kbdir, capsys):
    (tmp_path / "adir.jsonl").mkdir()
    assert main(["import", str(tmp_path / "adir.jsonl"), "--kb", str(kbdir)]) == 2
    assert "adir.jsonl is a directory, not a data file" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "no" / "such" / "dir" / "x.nq"), "--kb", str(kbdir)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: cannot write") and "No such file or directory" in err and err.count("\n") == 1
    assert main(["export", str(tmp_path / "adir.jsonl"), "--kb", str(kbdir), "--format", "jsonl"]) == 2
    assert "it is a directory" in capsys.readouterr().err


def test_python_api_names_bad_values(kbdir):
    kb = KnowledgeBase("link")
    with pytest.raises(DataFormatError, match="the value of 'class' must be a string or a list of strings, not int 3"):
        kb.observe({"class": 3})
    with pytest.raises(QueryError, match="cannot read int 5 as known pairs"):
        kb.ask(5, target="room", reasoner="prior")
    with pytest.raises(QueryError, match="the target must be a role name"):
        kb.ask({"class": "cup"}, target=7, reasoner="prior")
    with pytest.raises(QueryError, match="single-valued but the query knows 'bowl' and 'cup'"):
        kb.ask("class=cup class=bowl", target="room", reasoner="prior")
    assert len(kb) == 0


@pytest.mark.parametrize("argv,message", [
    (["--top", "-3"], "argument --top: must be at least 1, not -3"),
    (["--top", "0"], "argument --top: must be at least 1, not 0"),
    (["--lock-timeout", "soon"], "argument --lock-timeout: 'soon' is not a number of seconds"),
])
def test_bad_numbers_are_refused_by_name(kbdir, capsys, argv, message):
    with pytest.raises(SystemExit) as e:
        main(["ask", "class=cup", "--target", "room", "--kb", str(kbdir), "--reasoner", "prior", *argv])
    assert e.value.code == 2 and message in capsys.readouterr().err


def test_a_closed_pipe_ends_quietly(kbdir):
    cmd = LINKKB + ["sparql", "SELECT ?s ?p ?o WHERE { ?s ?p ?o }", "--kb", str(kbdir)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert p.stdout.readline()                                    # read one line, then close: like | head -1
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait(timeout=60)
    assert p.returncode in (0, 141) and "Traceback" not in err and "BrokenPipe" not in err


# ---- read-only SPARQL -----------------------------------------------------------------------------------

@pytest.mark.parametrize("query,word", [
    ("INSERT DATA { <urn:a> <urn:b> <urn:c> }", "INSERT"),
    ("PREFIX ex: <http://ex/>\nDELETE WHERE { ?s ?p ?o }", "DELETE"),
    ("CLEAR ALL", "CLEAR"), ("LOAD <http://example.org/x.ttl>", "LOAD"), ("DROP GRAPH <urn:g>", "DROP"),
])
def test_sparql_refuses_updates_by_name(kbdir, capsys, query, word):
    before = _state(kbdir)
    assert main(["sparql", query, "--kb", str(kbdir)]) == 2
    assert f"error: updates are not allowed here ({word})" in capsys.readouterr().err
    assert _state(kbdir) == before
    with KnowledgeBase(path=kbdir, read_only=True) as kb, pytest.raises(QueryError, match="updates are not allowed"):
        kb.sparql(query)


def test_sparql_keywords_inside_strings_iris_and_names_are_fine(kbdir):
    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        rows = kb.sparql('SELECT ?delete WHERE { BIND("INSERT DATA SERVICE" AS ?delete) '
                         'FILTER(?delete != <http://ex/SERVICE>) } # DROP ALL')
        assert rows.tuples() == [("INSERT DATA SERVICE",)]


def test_sparql_does_not_follow_service_unless_asked(kbdir, capsys):
    query = "SELECT * WHERE { SERVICE <http://127.0.0.1:1/sparql> { ?s ?p ?o } }"
    assert main(["sparql", query, "--kb", str(kbdir)]) == 2
    assert "over the network; linkkb does not do that unless asked: add --allow-service" in capsys.readouterr().err
    assert main(["sparql", query, "--kb", str(kbdir), "--allow-service", "--timeout", "20"]) == 2
    err = capsys.readouterr().err                               # asked: the unreachable endpoint is one line
    assert err.startswith("error: the query failed") and err.count("\n") == 1


# 65 triples to the 5th power: minutes of work, so it is still running when the tests stop it (the
# 4th power took 2.7 s on the 2-core VM in 2026-12, too close to the 1 s the Ctrl-C test waits)
CARTESIAN = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?p ?b . ?c ?q ?d . ?e ?r ?f . ?g ?s ?h . ?i ?t ?j }"
SHORTER = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?p ?b . ?c ?q ?d . ?e ?r ?f . ?g a lk:Observation }"  # ~1 s


def test_sparql_times_out(kbdir):
    out = subprocess.run(LINKKB + ["sparql", CARTESIAN, "--kb", str(kbdir), "--timeout", "0.5"],
                         capture_output=True, text=True, timeout=60)    # minutes of work: only abandoning it ends it here
    assert out.returncode == 2 and "the query ran longer than 0.5 s and was abandoned" in out.stderr
    with KnowledgeBase(path=kbdir, read_only=True) as kb:      # in this process: the abandoned query
        with pytest.raises(QueryError, match="longer than 0.05 s"):   # finishes on its own in about 1 s
            kb.sparql(SHORTER, timeout=0.05)
        assert kb.sparql(SHORTER, timeout=60)[0]["n"] == kb.store.count() ** 3 * 9   # and the KB still answers


def _wait_until_open(pid: int, folder: Path, timeout: float = 60.0) -> None:
    """Wait until process ``pid`` has a file of ``folder`` open (Linux: /proc/PID/fd), i.e. it is past
    Python's start-up and inside the command, so that a signal sent next tests the command's Ctrl-C
    handling even on a loaded machine; elsewhere wait a fixed 3 s."""
    fds = Path(f"/proc/{pid}/fd")
    if not fds.exists():
        time.sleep(3.0)
        return
    deadline, where = time.monotonic() + timeout, str(folder.resolve())
    while time.monotonic() < deadline:
        try:
            if any(os.readlink(fd).startswith(where) for fd in fds.iterdir()):
                return
        except OSError:                     # an fd closed while listing
            pass
        time.sleep(0.05)
    raise AssertionError(f"process {pid} did not open {folder} within {timeout} s")


def _default_sigint() -> None:
    """In the child, before exec: Ctrl-C as a terminal gives it. A test run started in the background
    (``make test &``) inherits SIGINT ignored, and Python then leaves it ignored, as it should."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sparql_honours_ctrl_c_at_once(kbdir):
    p = subprocess.Popen(LINKKB + ["sparql", CARTESIAN, "--kb", str(kbdir), "--timeout", "120"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        _wait_until_open(p.pid, kbdir)                          # started (a loaded machine imports slowly)
        time.sleep(1.0)                                         # and deep in the query
        p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=30)[1]                      # the query alone would run for minutes
    finally:
        if p.poll() is None:                                    # a failure must not leave the query running
            p.kill()
            p.communicate()
    assert p.returncode == 130 and err.strip() == "cancelled"
    # the folder is free again: a writer can open it at once
    with KnowledgeBase(path=kbdir, lock_timeout=1) as kb:
        assert len(kb) == 9


def test_binary_sparql_query_file(kbdir, tmp_path, capsys):
    q = _line(tmp_path / "q.rq", b"\xff\xfe\x00")
    assert main(["sparql", str(q), "--kb", str(kbdir)]) == 2
    assert "q.rq is not UTF-8 text" in capsys.readouterr().err


def test_reimport_is_skipped_with_a_count_in_every_format(tmp_path, kbdir, capsys):
    """One rule: an observation is known by its IRI (exports carry it), else by its content."""
    rows = [{"object_id": i, "instance_id": i, "properties": [["class", "cup"], ["room", "kitchen"]]}
            for i in range(100, 104)]
    (tmp_path / "new.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert main(["import", str(tmp_path / "new.jsonl"), "--kb", str(kbdir)]) == 0
    assert capsys.readouterr().out.splitlines()[2].split()[:2] == ["4", "0"]
    assert main(["import", str(tmp_path / "new.jsonl"), "--kb", str(kbdir)]) == 0
    cap = capsys.readouterr()
    assert cap.out.splitlines()[2].split()[:3] == ["0", "4", "13"]
    assert "nothing imported: all 4 observations are already in the KB" in cap.err
    for fmt in ("nq", "ttl", "trig", "jsonl"):
        assert main(["export", str(tmp_path / f"all.{fmt}"), "--kb", str(kbdir)]) == 0
        capsys.readouterr()
        assert main(["import", str(tmp_path / f"all.{fmt}"), "--kb", str(kbdir)]) == 0
        assert capsys.readouterr().out.splitlines()[2].split()[:3] == ["0", "13", "13"], fmt
    write_jsonl(tmp_path / "twice.jsonl", [Observation.make({"class": "cup"}, object_id="t")] * 2)
    assert main(["import", str(tmp_path / "twice.jsonl"), "--kb", str(kbdir)]) == 0   # two identical lines: two
    assert capsys.readouterr().out.splitlines()[2].split()[:3] == ["2", "0", "15"]
