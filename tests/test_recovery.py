"""kill -9 at any moment of a write to a KB folder: the next open, reader or writer, finds the folder
exactly as before the command or exactly as after it, and leaves nothing of the killed write behind.
Real ``linkkb`` processes killed with SIGKILL, and the commit's own steps stopped one by one.
(How long the next open takes is measured in ``benchmarks/recovery.py``, not here.)"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from linkkb import KnowledgeBase
from linkkb.ontology import write_jsonl
from linkkb.io.sources import builtin_observations
from linkkb.store.folder import meta_of
from linkkb.store.staging import JOURNAL, Staging

LINKKB = [sys.executable, "-m", "linkkb.app.cli"]


def _state(folder: Path) -> tuple[frozenset, int, str]:
    """What a reader sees: the observation IRIs, the prediction count, the schema's name; and that
    the killed write left no staging folder, old store or journal."""
    with KnowledgeBase(path=folder, read_only=True) as kb:
        iris = frozenset(o.iri for o in kb.observations())
        preds = int(kb.sparql("SELECT (COUNT(?p) AS ?n) WHERE { GRAPH <urn:linkkb:predicted> "
                              "{ ?p a lk:Prediction } }")[0]["n"])
        name = kb.schema.name
    assert not [p.name for p in folder.iterdir() if p.name.startswith(".") or p.name == JOURNAL]
    return iris, preds, name


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("recovery")
    obs = builtin_observations()
    write_jsonl(d / "base.jsonl", obs[:100])
    write_jsonl(d / "new.jsonl", obs[100:])
    return d / "base.jsonl", d / "new.jsonl"


def _folder(tmp_path: Path, base: Path) -> Path:
    folder = tmp_path / "kb"
    subprocess.run(LINKKB + ["import", str(base), "--kb", str(folder)], check=True, capture_output=True, timeout=120)
    return folder


def _kill_after(cmd: list[str], marker: str | None, delay: float) -> int:
    """Start ``cmd``, wait for a stderr line starting with ``marker`` (None: its start), then
    ``delay`` seconds, then SIGKILL it. Returns its exit code."""
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if marker is not None:
        assert p.stderr is not None
        for line in p.stderr:
            if line.lstrip("\r").startswith(marker):
                break
    time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    return p.returncode


def test_sigkill_at_several_moments_of_an_import(tmp_path, data):
    base, new = data
    folder = _folder(tmp_path, base)
    before = _state(folder)
    with KnowledgeBase("link") as kb:
        after_iris = before[0] | frozenset(o.iri for o in _imported(kb, new))
    seen = set()
    for delay in (0.0, 0.2, 0.5, 1.0, 1.5, 2.5):
        rc = _kill_after(LINKKB + ["import", str(new), "--kb", str(folder)], "writing", delay)
        state = _state(folder)
        assert state[0] in (before[0], after_iris), (delay, rc, len(state[0]))
        assert state[1:] == before[1:]
        seen.add(state[0] == after_iris)
        if state[0] == after_iris:
            break
    assert False in seen                    # at least one kill landed inside the write
    with KnowledgeBase(path=folder) as kb:  # and a writer opens it after the kills, too
        assert int(kb.import_file(new)) in (0, len(after_iris) - len(before[0]))


def _imported(kb: KnowledgeBase, path: Path):
    kb.import_file(path)
    return kb.observations()


def test_sigkill_at_several_moments_of_infer(tmp_path, data):
    folder = _folder(tmp_path, data[0])
    subprocess.run(LINKKB + ["train", "--kb", str(folder), "--reasoner", "cooccur"], check=True,
                   capture_output=True, timeout=300)
    def cmd(kb: Path) -> list[str]:
        return LINKKB + ["infer", "--kb", str(kb), "--reasoner", "cooccur", "--roles", "fullness"]

    before = _state(folder)
    done = tmp_path / "done"
    shutil.copytree(folder, done)
    subprocess.run(cmd(done), check=True, capture_output=True, timeout=300)
    after = _state(done)
    assert after[1] > before[1]
    for delay in (0.5, 1.5, 3.0):
        _kill_after(cmd(folder), None, delay)
        state = _state(folder)
        assert state[0] == before[0] and state[1] in (before[1], after[1]), (delay, state[1])
        if state[1] == after[1]:
            before = state                  # a rerun replaces: the count after stays the same


def _staged(folder: Path, more: Path) -> tuple[Staging, dict, frozenset]:
    """A staged import up to (not including) its commit; returns the staging, the kb.json it commits
    and the IRIs the store holds after it."""
    kb = KnowledgeBase(path=folder)
    staging = Staging(folder, kb.store.path.name)
    staged = staging.open(kb.store)
    from linkkb.io.ingest import located, nquads

    staged.bulk_load(nquads(kb.facts, located([more]), "s"))
    meta = meta_of(kb.name, kb.store, uuid.uuid4().hex, kb.schema)
    staged.close()
    kb.close()
    with KnowledgeBase("link") as mem:
        mem.import_file(more)
        iris = frozenset(o.iri for o in mem.observations())
    return staging, meta, iris


@pytest.mark.parametrize("step", ["journal", "old store moved", "new store moved", "kb.json written"])
def test_a_commit_stopped_after_any_step_is_finished_by_the_next_open(tmp_path, data, step):
    folder = _folder(tmp_path, data[0])
    before = _state(folder)[0]
    staging, meta, new = _staged(folder, data[1])
    staging.write_journal(meta)
    store, old = folder / "oxigraph", folder / json.loads((folder / JOURNAL).read_text())["old"]
    if step != "journal":
        store.rename(old)
    if step in ("new store moved", "kb.json written"):
        staging.path.rename(store)
    if step == "kb.json written":
        (folder / "kb.json").write_text(json.dumps(meta, indent=1))
    iris, _, _ = _state(folder)              # a reader's open finishes it
    assert iris == before | new
    assert json.loads((folder / "kb.json").read_text())["data_version"] == meta["data_version"]


def test_an_uncommitted_staging_folder_is_dropped_by_the_next_open(tmp_path, data):
    folder = _folder(tmp_path, data[0])
    before = _state(folder)[0]
    version = json.loads((folder / "kb.json").read_text())["data_version"]
    _staged(folder, data[1])                 # loaded, never committed: as a kill before the journal
    assert _state(folder)[0] == before
    assert json.loads((folder / "kb.json").read_text())["data_version"] == version
