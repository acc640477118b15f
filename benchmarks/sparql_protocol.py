"""The W3C SPARQL 1.1 Protocol tests against ``linkkb serve`` and ``oxigraph serve`` in one run.

Starts both servers on loopback (linkkb with a token and ``--allow-updates``), replays every test of
the suite's manifest (``tests/data/w3c-protocol/``, through ``tests/w3c_protocol.py``: dataset tests
count only when their control passes too), prints passed / total for queries and updates apart with
each failure, and writes ``docs/results/sparql-protocol.json``.

    .venv/bin/python benchmarks/sparql_protocol.py
    .venv/bin/python benchmarks/sparql_protocol.py --out /tmp/protocol.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from run_record import write_record  # noqa: E402
from w3c_protocol import load_suite, run_suite, summary  # noqa: E402
from w3c_run import print_results, run_on_both_servers  # noqa: E402


def _oxigraph_version() -> str:
    import subprocess

    from servers import oxigraph_binary

    binary = oxigraph_binary()
    return subprocess.run([binary, "--version"], capture_output=True, text=True).stdout.strip() if binary else ""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "sparql-protocol.json")
    args = p.parse_args(argv)
    import linkkb
    import pyoxigraph

    cases = load_suite()
    servers = run_on_both_servers(lambda endpoint: run_suite(endpoint, cases), summary)
    print_results(servers, ["query", "update", "all"], 8)
    report = {"suite": "W3C SPARQL 1.1 Protocol (w3c/rdf-tests sparql/sparql11/protocol/manifest.ttl)",
              "command": "python benchmarks/sparql_protocol.py", "linkkb": linkkb.__version__,
              "pyoxigraph": pyoxigraph.__version__, "oxigraph_server": _oxigraph_version(),
              "controls": "a dataset test passes only if its control (one graph out of the protocol dataset, "
                          "or no update dataset: its ASK must be false) passes too",
              "servers": servers}
    write_record(args.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
