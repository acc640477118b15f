"""The test suite's own rules: hard dependencies are imported, never skipped; the CLI is imported,
never worked around."""

from __future__ import annotations

import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent
HARD = ("torch", "numpy", "rdflib", "pyoxigraph", "pluggy", "safetensors", "threadpoolctl", "hypothesis")


def test_no_test_skips_on_a_hard_dependency_or_works_around_the_cli():
    bad = []
    for path in sorted(TESTS.glob("*.py")):
        text = path.read_text()
        for dep in HARD:
            if re.search(rf"importorskip\(\s*['\"]{dep}['\"]", text):
                bad.append(f"{path.name}: importorskip({dep!r}) on a hard dependency")
        if re.search(r"from linkkb\.cli import main\s*\n(\s*return main.*\n)?\s*except ImportError", text):
            bad.append(f"{path.name}: an ImportError fallback around the CLI")
    assert bad == []
