"""What a benchmark's JSON record carries besides its results (the command that made it and the
machine it ran on), writing the record where the report reads it, and preparing the package as a
user's install has it (bytecode compiled) before whole processes are timed."""

from __future__ import annotations

import compileall
import importlib.util
import json
import os
import platform
import sys
from pathlib import Path


def run_fields() -> dict[str, object]:
    """The command line of this run, the machine's load average when it ended, its CPUs and Python."""
    return {"command": " ".join([Path(sys.argv[0]).as_posix(), *sys.argv[1:]]),
            "load_average": " ".join(f"{x:.2f}" for x in os.getloadavg()), "cpus": os.cpu_count(),
            "python": platform.python_version()}


def write_record(path: str | Path, record: dict) -> None:
    """Write ``record`` as indented JSON to ``path`` (its folder made) and say so."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1) + "\n")
    print(f"wrote {path}")


def compile_package() -> None:
    """Byte-compile linkkb's packages (pip does at install; an editable checkout run with
    PYTHONDONTWRITEBYTECODE would otherwise compile every module in every process)."""
    for name in ("linkkb", "linkkb.reasoners", "linkkb.ontology", "linkkb.adapters"):
        spec = importlib.util.find_spec(name)
        for where in (spec.submodule_search_locations or []) if spec else []:
            compileall.compile_dir(where, quiet=1)
