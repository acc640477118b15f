"""``linkkb export``: ``-`` is standard output; symbolic links, devices and FIFOs are refused with
one line and left as they were; the temporary file of an export killed with ``kill -9`` is removed
by the next export of the same file, and a live writer's temporary file is never touched."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import DataFormatError

LINKKB = [sys.executable, "-m", "linkkb.app.cli"]


@pytest.fixture(scope="module")
def kbdir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("export") / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe([{"class": "cup", "room": "kitchen"}, {"class": "pan", "room": "kitchen"}])
    return folder


def _export(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(LINKKB + ["export", *argv], capture_output=True, timeout=120)


def test_dash_writes_nquads_or_the_format_asked_to_stdout_and_no_file(kbdir, tmp_path):
    out = subprocess.run(LINKKB + ["export", "-", "--kb", str(kbdir)], capture_output=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.decode().splitlines()
    assert lines and all(line.endswith("<urn:linkkb:observed> .") for line in lines)
    assert out.stderr.decode().startswith("wrote standard output (nq): 2 observations")
    assert list(tmp_path.iterdir()) == []                                  # no file named '-'
    out = _export("-", "--format", "jsonl", "--kb", str(kbdir))
    rows = [json.loads(x) for x in out.stdout.decode().splitlines()]
    assert sorted(dict(r["properties"])["class"] for r in rows) == ["cup", "pan"]


def test_dash_from_the_python_api_streams_to_stdout(kbdir, capfdbinary):
    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        assert kb.export("-", "nt") == "-"
    assert capfdbinary.readouterr().out.decode().count(" .\n") > 10


def _one_error_line(out: subprocess.CompletedProcess, text: str) -> None:
    err = out.stderr.decode().strip().splitlines()
    assert out.returncode == 2 and len(err) == 1 and text in err[0], err


def test_a_symlink_is_refused_and_neither_it_nor_its_target_changes(kbdir, tmp_path):
    target = tmp_path / "real.nq"
    target.write_text("keep\n")
    (tmp_path / "link.nq").symlink_to(target)
    _one_error_line(_export(str(tmp_path / "link.nq"), "--kb", str(kbdir)), "it is a symbolic link")
    assert (tmp_path / "link.nq").is_symlink() and target.read_text() == "keep\n"


def test_a_fifo_and_a_device_are_refused(kbdir, tmp_path):
    os.mkfifo(tmp_path / "pipe")
    _one_error_line(_export(str(tmp_path / "pipe"), "--format", "nq", "--kb", str(kbdir)), "it is a FIFO")
    assert (tmp_path / "pipe").is_fifo()
    _one_error_line(_export("/dev/full", "--format", "nq", "--kb", str(kbdir)), "it is a character device")
    with KnowledgeBase(path=kbdir, read_only=True) as kb, pytest.raises(DataFormatError, match="a FIFO"):
        kb.export(tmp_path / "pipe", "nq")


HOLDER = textwrap.dedent("""
    import sys, time
    from linkkb.ontology import atomic_write
    with atomic_write(sys.argv[1]) as f:
        f.write("half of an export" * 1000)
        f.flush()
        print("writing", flush=True)
        time.sleep(600)
""")


def _temps(path: Path) -> list[Path]:
    return sorted(path.parent.glob(f".{path.name}.*.tmp"))


def test_the_temp_file_of_a_killed_export_is_removed_by_the_next_one_but_a_live_ones_is_kept(kbdir, tmp_path):
    out = tmp_path / "kb.nq"
    killed = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdout=subprocess.PIPE, text=True)
    live = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert killed.stdout.readline() == "writing\n" and live.stdout.readline() == "writing\n"
        assert len(_temps(out)) == 2
        killed.send_signal(signal.SIGKILL)
        killed.wait(timeout=30)
        assert len(_temps(out)) == 2                        # kill -9: its temporary file stays ...
        assert _export(str(out), "--kb", str(kbdir)).returncode == 0
        left = _temps(out)                                  # ... until the next export of the file
        assert len(left) == 1 and f".{live.pid}." in left[0].name
        assert out.read_text().count("<urn:linkkb:observed>") > 10
    finally:
        live.kill()
        live.wait(timeout=30)
        killed.stdout.close()
        live.stdout.close()
