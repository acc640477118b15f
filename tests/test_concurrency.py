"""Readers do not block readers; a writer waits for them, says so, and gives up after its timeout.
Real processes on one KB folder."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import Observation, write_jsonl

LINKKB = [sys.executable, "-m", "linkkb.app.cli"]
PYTHON = Path(sys.executable).name

READER = textwrap.dedent("""
    import sys
    from linkkb.knowledge_base import KnowledgeBase
    kb = KnowledgeBase(path=sys.argv[1], read_only=True, lock_timeout=5)
    print("open", len(kb), flush=True)
    sys.stdin.readline()                    # hold the folder until the test says "release"
    print("still", len(kb), flush=True)
    kb.close()
""")


def _obs(prefix: str, n: int) -> list[Observation]:
    return [Observation.make({"class": "cup", "room": "kitchen"}, object_id=f"{prefix}{i}") for i in range(n)]


def _kb(tmp_path: Path, n: int) -> Path:
    """A KB folder holding ``n`` observations."""
    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe(_obs("a", n))
    return folder


def _reader(folder: Path) -> subprocess.Popen:
    """A process that opens the folder read-only and holds it until a line arrives on its stdin (no
    sleeps: on a loaded machine another process may take seconds just to start)."""
    return subprocess.Popen([sys.executable, "-c", READER, str(folder)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_two_readers_share_the_folder_and_a_writer_waits_for_them(tmp_path):
    folder = _kb(tmp_path, 5)
    write_jsonl(tmp_path / "more.jsonl", _obs("b", 3))
    first = _reader(folder)
    assert first.stdout.readline().split() == ["open", "5"]
    second = _reader(folder)
    assert second.stdout.readline().split() == ["open", "5"]          # while the first still holds it
    writer = subprocess.Popen(LINKKB + ["import", str(tmp_path / "more.jsonl"), "--kb", str(folder),
                                        "--lock-timeout", "30"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    line = writer.stderr.readline()
    assert line.startswith(f"waiting for the KB at {folder}: in use (read by 2 processes: "), line
    assert f"pid {first.pid}: {PYTHON} -c" in line and f"pid {second.pid}: {PYTHON} -c" in line, line
    assert writer.poll() is None                                        # it waits, it does not fail
    # the readers finish with the data they opened; the writer then imports
    assert first.communicate("release\n", timeout=30)[0].split() == ["still", "5"]
    assert second.communicate("release\n", timeout=30)[0].split() == ["still", "5"]
    out, err = writer.communicate(timeout=60)
    assert writer.returncode == 0, err
    with KnowledgeBase(path=folder, read_only=True) as kb:
        assert len(kb) == 8


def test_a_writer_gives_up_after_its_timeout_with_one_line(tmp_path):
    folder = _kb(tmp_path, 2)
    write_jsonl(tmp_path / "more.jsonl", _obs("b", 2))
    reader = _reader(folder)
    assert reader.stdout.readline().split() == ["open", "2"]
    out = subprocess.run(LINKKB + ["import", str(tmp_path / "more.jsonl"), "--kb", str(folder),
                                   "--lock-timeout", "0.5"], capture_output=True, text=True, timeout=60)
    reader.communicate("release\n", timeout=30)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert lines[0].startswith("waiting for the KB at") and len(lines) == 2
    assert lines[1].startswith(f"error: the KB at {folder} is still in use (read by pid {reader.pid}: {PYTHON} -c) "
                               "after 0.5 s"), lines[1]
    with KnowledgeBase(path=folder, read_only=True) as kb:
        assert len(kb) == 2


def test_a_reader_waits_for_a_writer_and_names_it(tmp_path):
    folder = _kb(tmp_path, 2)
    writer = KnowledgeBase(path=folder)          # this process holds the folder as its writer
    try:
        out = subprocess.run(LINKKB + ["stats", "--kb", str(folder), "--lock-timeout", "0.3"], capture_output=True,
                             text=True, timeout=60)
    finally:
        writer.close()
    assert out.returncode == 2
    assert "in use (written by pid" in out.stderr and "still in use" in out.stderr
