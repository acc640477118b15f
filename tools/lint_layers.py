"""``lint-imports`` on the package as it installs: the layers contract of ``pyproject.toml``.

The project's folders map onto one import name (``kb/`` -> ``linkkb``, ``reasoners/`` ->
``linkkb.reasoners``, ... by ``[tool.setuptools.package-dir]``), which an editable install resolves
at import time; import-linter reads packages from disk, so run in the repository root it finds
``linkkb`` (``kb/``) without its subpackages. This lays the package out as ``pip install .`` does,
in a temporary folder, and runs ``lint-imports`` there (``make lint``; ``tests/test_layers.py``).

    .venv/bin/python tools/lint_layers.py
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:             # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def layout(out: Path) -> Path:
    """Copy the project's packages into ``out`` as one ``linkkb`` tree (the installed layout)."""
    dirs = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    for target, source in dirs.items():
        shutil.copytree(ROOT / source, out / target.replace(".", "/"), dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "data"))
    return out


def lint(out: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` over the layout in ``out`` with the contract of ``pyproject.toml``."""
    lint_imports = Path(sys.executable).with_name("lint-imports")
    env = {**os.environ, "PYTHONPATH": str(out)}
    return subprocess.run([str(lint_imports), str(ROOT / "pyproject.toml"), "--no-cache"],
                          cwd=out, env=env, capture_output=True, text=True, timeout=300)


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="linkkb-layers-") as tmp:
        proc = lint(layout(Path(tmp)))
    sys.stdout.write(proc.stdout)
    sys.stderr.write(proc.stderr)
    return proc.returncode


if __name__ == "__main__":
    raise SystemExit(main())
