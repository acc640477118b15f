"""Signals during ``linkkb import`` into a KB folder, in real subprocesses: SIGINT and SIGTERM roll
the import back and say so; SIGKILL leaves all or nothing and a folder that reopens; a failed or
cancelled first import leaves no folder. Small data and short timeouts keep this to seconds."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from linkkb.knowledge_base import KnowledgeBase

LINKKB = [sys.executable, "-m", "linkkb.app.cli"]
HOUSEHOLD = Path(__file__).resolve().parents[1] / "ontology" / "data" / "household.jsonl"
BASE, NEW = 40, 3000           # observations already in the KB, and in the file being imported (large
#                                 enough that a signal sent right after "writing" lands inside the write)


def _lines(n: int, prefix: str) -> str:
    """``n`` household observations with fresh ids (the file is cycled when ``n`` exceeds it)."""
    source = HOUSEHOLD.read_text().splitlines()
    out = []
    for i in range(n):
        d = json.loads(source[i % len(source)])
        lap = f"{prefix}{i // len(source)}-"
        d["object_id"], d["instance_id"] = f"{lap}{d['object_id']}", f"{lap}{d['instance_id']}"
        out.append(json.dumps(d))
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("signals")
    (d / "base.jsonl").write_text(_lines(BASE, "base-"))
    (d / "new.jsonl").write_text(_lines(NEW, "new-"))
    return d / "base.jsonl", d / "new.jsonl"


def _kb_with_base(tmp_path: Path, base: Path) -> Path:
    folder = tmp_path / "kb"
    subprocess.run(LINKKB + ["import", str(base), "--kb", str(folder)], check=True, capture_output=True, timeout=60)
    return folder


def _count(folder: Path) -> int:
    with KnowledgeBase(path=folder, lock_timeout=10) as kb:      # a writer's open: it must work after a kill
        return len(kb)


def _import_and_signal(folder: Path, data: Path, sig: int, delay: float) -> tuple[int, str]:
    """Start an import, wait until it says it writes, wait ``delay`` s more, send ``sig``."""
    p = subprocess.Popen(LINKKB + ["import", str(data), "--kb", str(folder)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    err = []
    assert p.stderr is not None
    for line in p.stderr:
        err.append(line)
        if line.startswith("writing "):
            break
    time.sleep(delay)
    p.send_signal(sig)
    rest = p.communicate(timeout=60)[1]
    return p.returncode, "".join(err) + rest


@pytest.mark.parametrize("sig,code,name", [(signal.SIGINT, 130, "SIGINT"), (signal.SIGTERM, 143, "SIGTERM")])
def test_a_signal_during_the_write_rolls_back_and_says_so(tmp_path, files, sig, code, name):
    folder = _kb_with_base(tmp_path, files[0])
    rc, err = _import_and_signal(folder, files[1], sig, 0.0)
    assert rc == code, err
    assert err.strip().splitlines()[-1] == f"cancelled, nothing imported ({name})"
    assert "Traceback" not in err
    assert _count(folder) == BASE
    assert not [p for p in folder.rglob("*.tmp")]


def test_a_signal_at_any_moment_is_all_or_nothing_and_the_message_tells_which(tmp_path, files):
    """Each signal leaves the KB as it was and says "cancelled", or (when it came after the commit)
    holds the whole file and says it was imported; never a part, never a wrong message."""
    folder = _kb_with_base(tmp_path, files[0])
    for delay in (0.2, 0.5, 0.9):
        before = _count(folder)
        rc, err = _import_and_signal(folder, files[1], signal.SIGINT, delay)
        after = _count(folder)
        assert "Traceback" not in err
        if "cancelled, nothing imported" in err:
            assert rc == 130 and after == before, (rc, err)
            continue
        # the signal came after the commit: the whole file is in. 130 with "interrupted after the
        # import was committed", 0 if it came after the report, -SIGINT if it came while the
        # interpreter exited (finalisation restores the default handler)
        assert after == before + NEW and "cancelled" not in err, (rc, err)
        if rc == 130:
            assert f"interrupted after the import was committed: {NEW} observations imported" in err, err
        else:
            assert rc in (0, -signal.SIGINT), (rc, err)
        break                      # a second try would only skip the file (already imported)


def test_sigkill_during_the_write_leaves_all_or_nothing_and_a_folder_that_reopens(tmp_path, files):
    folder = _kb_with_base(tmp_path, files[0])
    rc, _ = _import_and_signal(folder, files[1], signal.SIGKILL, 0.0)
    assert rc == -signal.SIGKILL                         # the kill right after "writing" hits the write
    n = _count(folder)                                   # reopens as a writer: no stale lock, no damage
    assert n in (BASE, BASE + NEW)
    if n == BASE:                                        # killed before the commit: a later kill (or a
        rc, _ = _import_and_signal(folder, files[1], signal.SIGKILL, 0.4)   # finished import) is all or
        n = _count(folder)                                                   # nothing as well
        assert (rc, n) in {(-signal.SIGKILL, BASE), (-signal.SIGKILL, BASE + NEW), (0, BASE + NEW)}
    with KnowledgeBase(path=folder, read_only=True) as kb:
        new = [o for o in kb.observations() if o.object_id.startswith("new-")]
    assert len(new) == n - BASE                          # never a part of the file


def test_a_cancelled_first_import_leaves_no_folder(tmp_path, files):
    folder = tmp_path / "fresh"
    rc, err = _import_and_signal(folder, files[1], signal.SIGTERM, 0.0)
    assert rc == 143 and "cancelled, nothing imported" in err
    assert not folder.exists()


def test_a_failed_first_import_leaves_no_folder(tmp_path):
    bad = tmp_path / "bad.jsonl"
    bad.write_text(_lines(5, "x-") + '{"object_id": 9, "properties": [["class", "cupp"]]}\n')
    out = subprocess.run(LINKKB + ["import", str(bad), "--kb", str(tmp_path / "fresh")], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "did you mean 'cup'" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "fresh").exists()
