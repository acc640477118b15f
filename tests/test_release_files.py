"""What a release carries besides code: the version on the command line, the PEP 561 marker, the licence."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import linkkb

try:
    import tomllib
except ModuleNotFoundError:             # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent


def test_version_flag_prints_the_package_version():
    r = subprocess.run([sys.executable, "-m", "linkkb.app.cli", "--version"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"linkkb {linkkb.__version__}"
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert config["project"]["version"] == linkkb.__version__


def test_py_typed_marker_ships_with_the_package():
    assert (Path(linkkb.__file__).parent / "py.typed").exists()
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "py.typed" in config["tool"]["setuptools"]["package-data"]["linkkb"]


def test_license_file_matches_the_declared_license():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert config["project"]["license"] == "MIT" and config["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text
