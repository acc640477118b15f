"""``make report`` writes every figure of the README and docs/ from docs/results/: the marked blocks
must be what it would write now, and the README stays a user's page (at most 300 lines)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_and_docs_are_what_make_report_writes():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "report.py"), "--check"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, "run `make report`:\n" + proc.stdout[-4000:] + proc.stderr[-2000:]


def test_every_marker_names_a_section_and_every_file_cited_exists():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import report
    finally:
        sys.path.pop(0)
    used = set()
    for path in report.DOCS:
        for m in report.MARKER.finditer(path.read_text()):
            assert m.group("name") in report.SECTIONS, (path.name, m.group("name"))
            used.add(m.group("name"))
    assert set(report.SECTIONS) - used == set(), "a section that no document shows"
    readme = (ROOT / "README.md").read_text()
    assert {"performance", "worlds-test", "household-missing-one"} <= {m.group("name")
                                                                        for m in report.MARKER.finditer(readme)}
    for name in {w.strip("`(),.:;") for w in readme.split() if "docs/results/" in w}:
        assert (ROOT / name[name.index("docs/results/"):]).exists(), name


def test_readme_is_at_most_300_lines():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 300
