"""The report's section on SPARQL over HTTP beside the engine's own server (``benchmarks/report.py``
imports this module, which registers it), from ``docs/results/sparql-speed.json``
(``benchmarks/sparql_speed.py``)."""

from __future__ import annotations

import json
from pathlib import Path

from report_common import markdown, section


@section("sparql-speed")
def sparql_speed(results: Path) -> str:
    run = json.loads((results / "sparql-speed.json").read_text())
    rows = []
    for row in run["rows"]:
        ox = row["oxigraph"]
        for request, server, m in (("trivial SELECT", "`oxigraph serve`", ox), ("trivial SELECT", "`linkkb serve`",
                                   row["linkkb"]), (f"`/ask` {run['reasoner']}", "`linkkb serve`", row["ask"])):
            rows.append([row["clients"], request, server, f"{m['rate']:.0f}", f"{m['p50']:.1f}", f"{m['p99']:.1f}",
                         f"{m['rate'] / ox['rate']:.2f}"])
    big = run["big"]
    s = run["slow"]
    text = markdown(["clients", "request", "server", "per s", "p50 ms", "p99 ms", "x oxigraph's SELECT rate"], rows)
    text += (f"\nA SELECT of every quad as SPARQL JSON ({big['linkkb']['bytes'] / 1e6:.1f} MB): first byte after "
             f"{big['linkkb']['first_ms']:.1f} ms on `linkkb serve`, {big['oxigraph']['first_ms']:.1f} ms on "
             f"`oxigraph serve`; all of it after {big['linkkb']['last_s']:.2f} s and {big['oxigraph']['last_s']:.2f} s.\n"
             f"\n{s['queries']} concurrent never-ending queries (a cartesian COUNT, `timeout={run['query_timeout']:g}`): "
             f"{s['status_503']} answered 503 ({s['at_once']} at once with `Retry-After`, the others at their limit, "
             f"the last after {s['slowest_s']:.1f} s); at most {s['peak_worker_processes']} worker processes meanwhile; "
             f"one client's `/ask` meanwhile p50 {s['ask_p50_ms']:.1f} ms, p99 {s['ask_p99_ms']:.1f} ms; afterwards "
             f"{s['processes_left']} processes left and {s['cpu_percent_after']:.1f} % of a core in use.\n"
             f"\n({run['machine']}, shared and busy: load average {run['load_before']:.1f} before the run"
             + (f", {run['load_after']:.1f} after" if "load_after" in run else "") +
             f"; the clients run on the same 2 cores; the worker processes counted with the server's pool of "
             f"{run.get('workers', 2)}; `python benchmarks/sparql_speed.py --reasoner {run['reasoner']}"
             + (" --kb DIR`, the model trained into DIR before the run)\n" if run.get("trained_before") else "`)\n"))
    return text
