"""What the command line says on stderr: ``--quiet`` leaves errors only, ``-v`` adds each HTTP request
and linkkb's log, progress bars are drawn only on a terminal, and the import bar knows its total."""

from __future__ import annotations

import io
import subprocess
import sys

import pytest

from linkkb.app.commands import common
from linkkb.io.ingest import jsonl_records
from linkkb.ontology import write_jsonl


def _linkkb(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "linkkb", *args], capture_output=True, text=True, timeout=300)


def test_quiet_leaves_only_the_output_and_errors(tmp_path, observations):
    write_jsonl(tmp_path / "obs.jsonl", observations)
    loud = _linkkb("import", str(tmp_path / "obs.jsonl"), "--kb", str(tmp_path / "a"))
    assert loud.returncode == 0 and "writing" in loud.stderr, loud.stderr
    quiet = _linkkb("import", str(tmp_path / "obs.jsonl"), "--kb", str(tmp_path / "b"), "--quiet")
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
    assert "imported" in quiet.stdout
    bad = _linkkb("stats", "--kb", str(tmp_path / "nowhere"), "-q")
    assert bad.returncode == 2 and bad.stderr.startswith("error: "), bad.stderr


def test_verbose_shows_each_request_to_a_remote_store(sparql_server, tmp_path):
    out = subprocess.run([sys.executable, "-m", "linkkb", "stats", "--store", "sparql", "--endpoint",
                          sparql_server + "/query", "-v"], capture_output=True, text=True, timeout=300,
                         env={"PATH": "/usr/bin:/bin", "XDG_DATA_HOME": str(tmp_path)})
    assert out.returncode == 0, out.stderr
    assert f'HTTP Request: POST {sparql_server}/query "HTTP/1.1 200 OK"' in out.stderr
    plain = subprocess.run([sys.executable, "-m", "linkkb", "stats", "--store", "sparql", "--endpoint",
                            sparql_server + "/query"], capture_output=True, text=True, timeout=300,
                           env={"PATH": "/usr/bin:/bin", "XDG_DATA_HOME": str(tmp_path)})
    assert "HTTP Request" not in plain.stderr


class _Stream(io.StringIO):
    def __init__(self, tty: bool) -> None:
        super().__init__()
        self._tty = tty

    def isatty(self) -> bool:
        return self._tty


@pytest.mark.parametrize("tty, verbosity, no_progress, shown", [
    (True, 1, False, True), (False, 1, False, False), (True, 0, False, False), (True, 1, True, False)])
def test_progress_bars_only_on_a_terminal(monkeypatch, tty, verbosity, no_progress, shown):
    monkeypatch.setattr(sys, "stderr", _Stream(tty))
    monkeypatch.setattr(common, "VERBOSITY", [verbosity])

    class Args:
        pass

    args = Args()
    args.no_progress = no_progress
    assert common.show_progress(args) is shown


def test_the_import_bar_counts_the_records_of_json_lines_files(tmp_path):
    (tmp_path / "a.jsonl").write_text('{"a": 1}\n\n{"a": 2}\n{"a": 3}')      # a blank line, no final newline
    (tmp_path / "b.jsonl").write_text('{"a": 1}\n' * 1000)
    assert jsonl_records([tmp_path / "a.jsonl", tmp_path / "b.jsonl"]) == 1003
    assert jsonl_records([tmp_path / "a.jsonl", tmp_path / "c.ttl"]) is None
    assert jsonl_records([tmp_path / "missing.jsonl"]) is None
