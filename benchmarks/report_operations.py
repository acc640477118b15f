"""Report sections on operations: a misbehaving remote store (``remote-limits.json``), ``stats`` and
signals on a big KB folder (``operations.json``), ``import linkkb`` (``import-time.json``)."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from report_common import markdown, section


@section("remote-limits")
def remote_limits(results: Path) -> str:
    run = json.loads((results / "remote-limits.json").read_text())
    rows = [[r["endpoint"], f"`{r['command']}`", f"{r['seconds']:.2f} s", r["code"], f"{r['rss_mb']:.0f} MB",
             "yes" if r["traceback"] else "no"] for r in run["rows"]]
    return (markdown(["endpoint", "command", "wall", "exit", "peak RSS", "traceback"], rows)
            + f"\n(store timeout {run['timeout_s']:g} s; one fresh process each, interpreter start included; "
              f"load average {run['load_average']} on {run['cpus']} cores; `{run['command']}`)\n")


@section("operations")
def operations(results: Path) -> str:
    run = json.loads((results / "operations.json").read_text())
    st = run["stats"]
    rows = [[f"`linkkb stats --kb DIR`, {st['observations']:,} observations (whole process)",
             f"{statistics.median(st['cli_s']):.2f} s"],
            ["`KnowledgeBase.stats()` (in process)", f"{statistics.median(st['api_s']):.3f} s"]]
    rows += [[f"`{r['command']}`: {r['signal']} {run['after_s']:g} s in, to exit", f"{r['median_s']:.2f} s "
              f"(exit {', '.join(str(x['code']) for x in r['runs'])}; partial output left: "
              f"{sum(x['left_output'] for x in r['runs'])})"] for r in run["signals"]]
    return (markdown(["what", f"median of {run['repeats']}"], rows)
            + f"\n(load average {run['load_average']} on {run['cpus']} cores; `{run['command']}`)\n")


@section("import-time")
def import_time(results: Path) -> str:
    run = json.loads((results / "import-time.json").read_text())
    rows = [[f"`{r['statement']}`", f"{r['median']:.3f} s", "yes" if r["numpy"] else "no",
             "yes" if r["torch"] or r["rdflib"] else "no"] for r in run["rows"]]
    return (markdown(["statement", "median", "numpy", "torch / rdflib"], rows)
            + f"\n(in a fresh process, {run['runs']} runs; load average {run['load_average']}; `{run['command']}`)\n")
