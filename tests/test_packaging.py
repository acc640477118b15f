"""Building linkkb prints no setuptools warning (the shipped data is declared as package data) and
the wheel holds the data the built-in world needs."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_wheel_builds_without_setuptools_warnings_and_ships_the_data(tmp_path):
    src = shutil.copytree(REPO, tmp_path / "src", ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis", "docs", "examples"))
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
                          "--disable-pip-version-check", "-w", str(tmp_path / "dist"), str(src)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    text = out.stdout + out.stderr
    assert "linkkb.ontology.data" not in text and "BuildBackendWarning" not in text, text
    assert "SetuptoolsDeprecationWarning" not in text, text
    wheel = next((tmp_path / "dist").glob("linkkb-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"linkkb/ontology/data/household.jsonl", "linkkb/ontology/data/household.json",
            "linkkb/ontology/link.ttl", "linkkb/reasoners/builtin.py"} <= names
