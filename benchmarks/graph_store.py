"""The W3C SPARQL 1.1 Graph Store HTTP Protocol tests against ``linkkb serve`` and ``oxigraph serve``
in one run.

Starts both servers on loopback (linkkb with a token, ``--allow-updates`` and ``--allow-drop-all``,
which the empty store before each test needs), replays every test of the suite's two manifests
(``tests/data/w3c-graph-store/``, through ``tests/w3c_graph_store.py``) at each server's ``/store``,
prints passed / total by the feature each test requires, with each failure, and writes
``docs/results/graph-store.json``.

    .venv/bin/python benchmarks/graph_store.py
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from run_record import write_record  # noqa: E402
from w3c_graph_store import load_suite, run_suite, summary  # noqa: E402
from w3c_run import print_results, run_on_both_servers  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "graph-store.json")
    args = p.parse_args(argv)
    import linkkb
    import pyoxigraph

    cases = load_suite()

    def run(endpoint) -> list[dict]:
        store = endpoint.query_url.rsplit("/", 1)[0] + "/store"
        return run_suite(store, endpoint.headers, endpoint.update_url, cases)

    servers = run_on_both_servers(run, summary)
    kinds = [k for k in next(iter(servers.values()))["summary"] if k != "all"] + ["all"]
    print_results(servers, kinds, 18, lambda k: k.replace("GraphIdentification", ""))
    report = {"suite": "W3C SPARQL 1.1 Graph Store HTTP Protocol (w3c/rdf-tests "
                       "sparql/sparql11/graph-store-protocol/manifest-direct.ttl and manifest-indirect.ttl)",
              "command": "python benchmarks/graph_store.py", "linkkb": linkkb.__version__,
              "pyoxigraph": pyoxigraph.__version__,
              "checks": "each test on an empty store; statuses as the manifest lists them; a GET's graph "
                        "isomorphic to the expected one, in the expected media type",
              "servers": servers}
    write_record(args.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
