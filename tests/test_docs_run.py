"""Every code block of README.md and docs/*.md runs, so a document that drifts from the code fails.

Each document runs in a fresh temporary folder (its blocks in order, python blocks in one namespace,
sh blocks with this environment's ``linkkb`` first on PATH); how blocks are marked as illustrative,
slow, servers or expected output is in ``tests/doc_blocks.py``. ``LINKKB_DOC_TESTS=all`` also runs
the blocks marked slow.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from doc_blocks import ROOT, Block, as_dicts, blocks, documents  # noqa: E402

RUNNER = Path(__file__).with_name("doc_blocks.py")
ALL = os.environ.get("LINKKB_DOC_TESTS") == "all"
RUNS = ("python", "sh", "serve")


def _runnable(items: list[Block]) -> list[Block]:
    out = []
    for b in items:
        if b.action == "slow" and ALL:
            b = replace(b, action="python" if b.language == "python" else "sh")
        out.append(b)
    return out


def _run(items: list[Block], folder: Path, timeout: float = 1500.0) -> list[dict]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("LINKKB_")}    # the docs say what they set
    env.update({"PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
                "OMP_NUM_THREADS": "1", "LINKKB_HOME": str(folder / ".linkkb"), "PYTHONPATH": ""})
    spec, results = folder / ".blocks.json", folder / ".results.json"
    spec.write_text(json.dumps({"blocks": as_dicts(items), "env": env, "timeout": timeout}))
    subprocess.run([sys.executable, str(RUNNER), str(spec), str(results)], cwd=folder, env=env, check=True,
                   timeout=timeout)
    return json.loads(results.read_text())


def _check(items: list[Block], results: list[dict]) -> None:
    """Every run block succeeded; every output block's lines are in its run block's output."""
    by_where = {r["where"]: r for r in results}
    failed = [r for r in results if not r["ok"]]
    assert not failed, f"{failed[0]['where']} failed:\n{failed[0]['output'][-4000:]}"
    last = None
    for b in items:
        where = f"{b.file}:{b.line}"
        if b.action in RUNS:
            assert where in by_where, f"{where} did not run"
            last = by_where[where]
        elif b.action == "output":
            assert last is not None, f"{where}: an output block with no run block before it"
            printed = [" ".join(line.split()) for line in last["output"].splitlines()]
            for line in b.code.splitlines():
                want = " ".join(line.split())
                assert not want or any(want in got for got in printed), \
                    f"{where}: {line!r} is not in what {last['where']} printed:\n{last['output'][-3000:]}"


def _name(path: Path) -> str:
    return str(path.relative_to(ROOT))


def _has_code(path: Path) -> bool:
    try:
        return any(b.action in RUNS + ("slow",) for b in blocks(path))
    except ValueError:              # a block that does not say what it is: its test says where
        return True


RUNNABLE = [p for p in documents() if _has_code(p)]


@pytest.mark.parametrize("path", RUNNABLE, ids=_name)
def test_the_document_runs(path, tmp_path):
    items = _runnable(blocks(path))
    if not any(b.action in RUNS for b in items):
        pytest.skip(f"{_name(path)}: every block is marked slow (LINKKB_DOC_TESTS=all runs them)")
    _check(items, _run(items, tmp_path))


def test_every_block_says_what_it_is(capsys):
    """Every block of every document is run, content, or marked illustrative / slow with a reason
    (``blocks`` refuses anything else); the counts go to the test log."""
    counts: Counter = Counter()
    for path in documents():
        for b in blocks(path):
            counts[b.action] += 1
            assert b.action not in ("skip", "slow") or len(b.note) > 10, f"{b.file}:{b.line}: say why"
    with capsys.disabled():
        print("\ndoc blocks:", ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    assert counts["python"] + counts["sh"] > counts["skip"] + counts["slow"]


def test_the_runner_fails_what_fails(tmp_path):
    """The runner is no rubber stamp: a failing command, a failing assert and output that was not
    printed are caught, and a later block does not run after a failure."""
    doc = tmp_path / "doc.md"
    doc.write_text("```sh\necho hello\n```\n<!-- doc-test: output -->\n```text\nhello\n```\n"
                   "```python\nassert 1 + 1 == 3\n```\n```sh\ntouch never\n```\n")
    items = _doc_blocks(doc)
    results = _run(items, tmp_path, timeout=120)
    assert [(r["action"], r["ok"]) for r in results] == [("sh", True), ("output", True), ("python", False)]
    assert not (tmp_path / "never").exists()
    with pytest.raises(AssertionError, match="failed"):
        _check(items, results)
    doc.write_text("```sh\necho hello\n```\n<!-- doc-test: output -->\n```text\ngoodbye\n```\n")
    items = _doc_blocks(doc)
    with pytest.raises(AssertionError, match="goodbye"):
        _check(items, _run(items, tmp_path, timeout=120))
    oxigraph = Path(sys.executable).with_name("oxigraph")
    doc.write_text(f"## A\n<!-- doc-test: serve -->\n```sh\n{oxigraph} serve --location s --bind 127.0.0.1:7999\n```\n"
                   "```sh\ncurl -sf http://127.0.0.1:7999/ > up.txt\n```\n## B\n"
                   "```sh\n! curl -sf http://127.0.0.1:7999/\n```\n")
    items = _doc_blocks(doc)
    _check(items, _run(items, tmp_path, timeout=120))          # up in its section, stopped after it
    assert (tmp_path / "up.txt").exists()
    doc.write_text("```\nuntagged\n```\n")
    with pytest.raises(ValueError, match="needs a language"):
        _doc_blocks(doc)


def _doc_blocks(doc: Path) -> list[Block]:
    import doc_blocks

    old = doc_blocks.ROOT
    doc_blocks.ROOT = doc.parent
    try:
        return blocks(doc)
    finally:
        doc_blocks.ROOT = old
