"""What the W3C suite benchmarks share (``sparql_protocol.py``, ``graph_store.py``): one suite run
against ``linkkb serve`` (updates and DROP ALL allowed, so each test can empty the store first) and
``oxigraph serve`` in one temporary folder, and the table of passed / total per group with each
failure."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Callable

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from w3c_protocol import linkkb_endpoint, oxigraph_endpoint  # noqa: E402


def run_on_both_servers(run: Callable[..., list[dict]], summary: Callable[[list[dict]], dict]) -> dict[str, dict]:
    """Server name -> {"summary": summary(results), "tests": results} of ``run(endpoint)`` on each."""
    servers = {}
    with tempfile.TemporaryDirectory() as tmp:
        with_drop_all = lambda folder: linkkb_endpoint(folder, drop_all=True)  # noqa: E731  (the suite's resets)
        for start, where in ((with_drop_all, "kb"), (oxigraph_endpoint, "oxigraph")):
            with start(Path(tmp) / where) as endpoint:
                results = run(endpoint)
            servers[endpoint.name] = {"summary": summary(results), "tests": results}
    return servers


def print_results(servers: dict[str, dict], groups: list[str], width: int, label: Callable[[str], str] = str) -> None:
    """A row per server of passed / total per group, then each failed test with why."""
    print(f"{'server':<16} " + " ".join(f"{label(k):>{width}}" for k in groups))
    for name, s in servers.items():
        cells = [f"{s['summary'][k]['passed']}/{s['summary'][k]['total']}" for k in groups]
        print(f"{name:<16} " + " ".join(f"{c:>{width}}" for c in cells))
        for r in s["tests"]:
            if not r["passed"]:
                print(f"  {name} fails {r['name']}: {r['why'][:160]}")
