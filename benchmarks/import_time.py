"""How long ``import linkkb`` takes, and whether it pulls in torch, rdflib or numpy (it must not).

Median of several fresh interpreter processes, for a few entry points (the time of the statement
itself, in the process; the interpreter's own start is not counted). Prints the table, and writes it
to ``--txt`` (with the machine's load average) and ``--json``.

    python benchmarks/import_time.py [--runs 7] [--txt docs/results/import-time.txt] [--json docs/results/import-time.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

STATEMENTS = {
    "import linkkb": "import linkkb",
    "import linkkb.ontology": "import linkkb.ontology",
    "from linkkb import Observation": "from linkkb import Observation",
    "the CLI's parser (linkkb --help)": "from linkkb.app.cli import build_parser; build_parser()",
    "from linkkb import KnowledgeBase": "from linkkb import KnowledgeBase",
    "linkkb.KnowledgeBase('link')": "import linkkb; linkkb.KnowledgeBase('link')",
}

MODULES = ("torch", "rdflib", "pyoxigraph", "numpy")

PROBE = """
import sys, time
t = time.perf_counter()
{stmt}
dt = time.perf_counter() - t
import json
print(json.dumps({{"seconds": dt, **{{m: m in sys.modules for m in {modules!r}}}}}))
"""


def measure(stmt: str, runs: int) -> dict:
    results = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, "-c", PROBE.format(stmt=stmt, modules=MODULES)], capture_output=True,
                             text=True, check=True)
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return {"median": statistics.median(r["seconds"] for r in results),
            "min": min(r["seconds"] for r in results),
            **{k: any(r[k] for r in results) for k in MODULES}}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=7)
    p.add_argument("--txt", default=None, help="also write the table here (docs/results/import-time.txt)")
    p.add_argument("--json", default=None, help="and the numbers here (docs/results/import-time.json)")
    args = p.parse_args()
    rows = [(name, measure(stmt, args.runs)) for name, stmt in STATEMENTS.items()]
    width = max(len(n) for n, _ in rows)
    lines = [f"{'statement':<{width}}  {'median s':>8}  {'min s':>6}  " + "  ".join(MODULES)]
    for name, r in rows:
        lines.append(f"{name:<{width}}  {r['median']:>8.3f}  {r['min']:>6.3f}  "
                     + "  ".join(f"{str(r[m]):<{len(m)}}" for m in MODULES))
    first = rows[0][1]
    ok = first["median"] < 0.5 and not first["torch"] and not first["rdflib"]
    lines.append(f"import linkkb: {'OK' if ok else 'TOO SLOW OR TOO HEAVY'} (target < 0.5 s, no torch, no rdflib); "
                 f"{args.runs} fresh processes each")
    print("\n".join(lines))
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    command = " ".join([Path(sys.argv[0]).as_posix(), *sys.argv[1:]])
    if args.txt:
        Path(args.txt).write_text(f"# {command}   (load average: {load}; {os.cpu_count()} cpus)\n" + "\n".join(lines) + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps({"benchmark": "import_time", "command": command, "load_average": load,
                                               "python": platform.python_version(), "cpus": os.cpu_count(),
                                               "runs": args.runs, "target_s": 0.5,
                                               "rows": [{"statement": n, **r} for n, r in rows]}, indent=1) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
