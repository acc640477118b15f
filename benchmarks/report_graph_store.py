"""The report's section on the W3C Graph Store Protocol tests at ``/store`` (``benchmarks/report.py``
imports this module, which registers it), from ``docs/results/graph-store.json``
(``benchmarks/graph_store.py``)."""

from __future__ import annotations

import json
from pathlib import Path

from report_common import markdown, section

KINDS = (("IndirectGraphIdentification", "indirect (`?graph=`)"), ("DirectGraphIdentification", "direct (URL)"),
         ("POSTGraphCreation", "POST creates a graph"), ("Core", "default graph"), ("all", "all"))


@section("graph-store")
def graph_store(results: Path) -> str:
    run = json.loads((results / "graph-store.json").read_text())
    rows = []
    for server, got in run["servers"].items():
        s = got["summary"]
        failed = ", ".join(f"`{r['name']}`" for r in got["tests"] if not r["passed"]) or "none"
        rows.append([f"`{server}`", *(f"{s[k]['passed']}/{s[k]['total']}" for k, _ in KINDS), failed])
    return markdown(["server (same run, loopback)", *(label for _, label in KINDS), "failed"], rows) + \
        "\n(`graph-store.json`: `python benchmarks/graph_store.py`)\n"
