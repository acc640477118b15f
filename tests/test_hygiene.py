"""The test suite's own rules: hard dependencies are imported, never skipped; the CLI is imported,
never worked around."""

from __future__ import annotations

import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent
HARD = ("torch", "numpy", "rdflib", "pyoxigraph", "pluggy", "safetensors", "threadpoolctl", "hypothesis")


def problems(name: str, text: str) -> list[str]:
    """What breaks the suite's rules in one test file's text."""
    bad = []
    for dep in HARD:
        if re.search(rf"importorskip\(\s*['\"]{dep}['\"]", text):
            bad.append(f"{name}: importorskip({dep!r}) on a hard dependency")
    if re.search(r"import linkkb\.app\.cli\b|from linkkb\.app(\.cli)? import", text) and \
            re.search(r"from linkkb\.app(\.cli)? import [^\n]*\n(\s*.*\n)?\s*except ImportError", text):
        bad.append(f"{name}: an ImportError fallback around the CLI")
    return bad


def test_the_rules_catch_what_they_name():
    """The checks below can fail: each rule finds its own example (the CLI's real import path)."""
    assert problems("x.py", "torch = pytest.importorskip('torch')\n")
    assert problems("x.py", "try:\n    from linkkb.app.cli import main\nexcept ImportError:\n    main = None\n")
    assert problems("x.py", "from linkkb.app.cli import main\n\nmain(['stats'])\n") == []


def test_no_test_skips_on_a_hard_dependency_or_works_around_the_cli():
    files = [p for p in sorted(TESTS.glob("*.py")) if p.name != Path(__file__).name]   # not the examples above
    bad = [p for path in files for p in problems(path.name, path.read_text())]
    assert bad == []
