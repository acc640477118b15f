"""The SPARQL client matrix: SPARQLWrapper, rdflib's ``SPARQLStore`` and curl against ``linkkb serve``
and ``oxigraph serve`` holding the same data (``tests/sparql_clients.py``). Prints which check works
on which server and writes ``docs/results/sparql-clients.json``.

    .venv/bin/python benchmarks/sparql_clients.py
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from run_record import write_record  # noqa: E402
from sparql_clients import served_pair, run_matrix  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "sparql-clients.json")
    args = p.parse_args(argv)
    import importlib.metadata as md

    servers = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, serve in served_pair(Path(tmp)).items():
            with serve() as endpoint:
                servers[name] = run_matrix(endpoint)
    names = list(next(iter(servers.values())))
    width = max(map(len, names))
    print(f"{'check':<{width}}  " + "  ".join(f"{s:<16}" for s in servers))
    for n in names:
        print(f"{n:<{width}}  " + "  ".join(f"{servers[s][n][:16]:<16}" for s in servers))
    versions = {pkg: md.version(pkg) for pkg in ("SPARQLWrapper", "rdflib", "pyoxigraph", "oxigraph", "linkkb")}
    report = {"command": "python benchmarks/sparql_clients.py", "versions": versions, "matrix": servers,
              "passed": {s: sum(v == "ok" for v in m.values()) for s, m in servers.items()}, "total": len(names)}
    write_record(args.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
