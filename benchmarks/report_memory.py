"""The report's section on object memory in a new process (``benchmarks/report.py`` imports this
module, which registers it): ``benchmarks/memory_cold_start.py``'s JSON as a table."""

from __future__ import annotations

import json
from pathlib import Path

from report_common import markdown, section


@section("object-memory-cold-start")
def object_memory_cold_start(results: Path) -> str:
    data = json.loads((results / "object-memory-cold-start.json").read_text())
    rows = []
    for r in data["rows"]:
        rows.append([f"{r['objects']:,}", f"{r['observations']:,}", f"{r['floor_s']:.2f}", f"{r['find_s']:.2f}",
                     f"{r['ask_s']:.2f}", f"{r['find_rebuild_s']:.2f}", f"{r['find_scan_s']:.2f}",
                     f"{r['first_find_in_process_ms']:.0f}", f"{r['find_ms']:.1f}", f"{r['ask_ms']:.2f}",
                     f"{r['fold_s']:.3f} ({r['folded_n']:,})", f"{r['train_s']:.0f}",
                     f"{r['load_before'][0]:.1f} / {r['load_after'][0]:.1f}"])
    table = markdown(["objects", "observations", "process floor s", "process find s", "process ask s",
                      "find, kept state rebuilt s", "find, store scan s", "first find in process ms", "find ms",
                      "object ask ms", "fold s (new obs.)", "train persistence s", "load before / after"], rows)
    runs = len(data["rows"][0].get("find_runs", [])) if data["rows"] else 0
    return (table + f"\nWall clock, medians of {runs} whole processes each (floor, find and ask in turn); machine: "
            f"{data.get('machine') or 'not recorded'}; load: the 1-minute load average before and after each "
            "size. 'process' is a whole `linkkb` process (interpreter start and imports included, the package's "
            "bytecode compiled as an installed package has it; 'floor' is `python -m linkkb --version`) after "
            "`linkkb train --reasoner persistence` kept the state; 'kept state rebuilt' is one `find` with the "
            "summary and the kept static answers removed (computed from the observation arrays and kept again); "
            "'store scan' one `find` with the observation arrays removed too (one SPARQL scan of the store); "
            "'fold' is what `kb.observe` spends folding new observations into the memory and its kept state "
            "(arrays, summary, static answers). Command: "
            "`.venv/bin/python benchmarks/memory_cold_start.py --repeats 5 --json "
            "docs/results/object-memory-cold-start.json`.\n")


@section("object-memory-untimed")
def object_memory_untimed(results: Path) -> str:
    r = json.loads((results / "object-memory-untimed.json").read_text())
    table = markdown(["KB", "objects asked", "answers marked untimed", "top p median", "top p max",
                      "top = most reported place", "top = place of its last row"],
                     [[r["kb"], r["objects"], r["untimed_answers"], f"{r['top_p_median']:.3f}", f"{r['top_p_max']:.3f}",
                       r["top_is_most_reported"], r["top_is_last_row"]]])
    return (table + f"\nEach object's location asked with `{r['reasoner']}` under it; 'last row' is the place an import "
            "timestamp would have made its last sighting. Command: `.venv/bin/python benchmarks/memory_untimed.py "
            "--json docs/results/object-memory-untimed.json`.\n")
