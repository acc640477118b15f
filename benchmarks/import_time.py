"""How long ``import linkkb`` takes, and whether it pulls in torch or rdflib (it must not).

Median of several fresh interpreter processes, for a few entry points.

    python benchmarks/import_time.py [--runs 7]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

STATEMENTS = {
    "import linkkb": "import linkkb",
    "import linkkb.ontology": "import linkkb.ontology",
    "from linkkb import KnowledgeBase": "from linkkb import KnowledgeBase",
    "linkkb.KnowledgeBase('link')": "import linkkb; linkkb.KnowledgeBase('link')",
}

PROBE = """
import sys, time
t = time.perf_counter()
{stmt}
dt = time.perf_counter() - t
import json
print(json.dumps({{"seconds": dt, "torch": "torch" in sys.modules, "rdflib": "rdflib" in sys.modules,
                  "pyoxigraph": "pyoxigraph" in sys.modules}}))
"""


def measure(stmt: str, runs: int) -> dict:
    results = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, "-c", PROBE.format(stmt=stmt)], capture_output=True, text=True, check=True)
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return {"median": statistics.median(r["seconds"] for r in results),
            "min": min(r["seconds"] for r in results),
            **{k: any(r[k] for r in results) for k in ("torch", "rdflib", "pyoxigraph")}}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=7)
    args = p.parse_args()
    rows = [(name, measure(stmt, args.runs)) for name, stmt in STATEMENTS.items()]
    width = max(len(n) for n, _ in rows)
    print(f"{'statement':<{width}}  {'median s':>8}  {'min s':>6}  torch  rdflib  pyoxigraph")
    for name, r in rows:
        print(f"{name:<{width}}  {r['median']:>8.3f}  {r['min']:>6.3f}  {str(r['torch']):<5}  {str(r['rdflib']):<6}  "
              f"{r['pyoxigraph']}")
    first = rows[0][1]
    ok = first["median"] < 0.5 and not first["torch"] and not first["rdflib"]
    print(f"import linkkb: {'OK' if ok else 'TOO SLOW OR TOO HEAVY'} (target < 0.5 s, no torch, no rdflib); "
          f"{args.runs} fresh processes each")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
