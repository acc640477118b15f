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
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from w3c_graph_store import load_suite, run_suite, summary  # noqa: E402
from w3c_protocol import linkkb_endpoint, oxigraph_endpoint  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "graph-store.json")
    args = p.parse_args(argv)
    import linkkb
    import pyoxigraph

    cases = load_suite()
    servers = {}
    with tempfile.TemporaryDirectory() as tmp:
        with_drop_all = lambda folder: linkkb_endpoint(folder, drop_all=True)  # noqa: E731  (the resets)
        for start, where in ((with_drop_all, "kb"), (oxigraph_endpoint, "oxigraph")):
            with start(Path(tmp) / where) as endpoint:
                store = endpoint.query_url.rsplit("/", 1)[0] + "/store"
                results = run_suite(store, endpoint.headers, endpoint.update_url, cases)
            servers[endpoint.name] = {"summary": summary(results), "tests": results}
    kinds = [k for k in next(iter(servers.values()))["summary"] if k != "all"] + ["all"]
    print(f"{'server':<16} " + " ".join(f"{k.replace('GraphIdentification', ''):>18}" for k in kinds))
    for name, s in servers.items():
        cells = [f"{s['summary'][k]['passed']}/{s['summary'][k]['total']}" for k in kinds]
        print(f"{name:<16} " + " ".join(f"{c:>18}" for c in cells))
        for r in s["tests"]:
            if not r["passed"]:
                print(f"  {name} fails {r['name']}: {r['why'][:160]}")
    report = {"suite": "W3C SPARQL 1.1 Graph Store HTTP Protocol (w3c/rdf-tests "
                       "sparql/sparql11/graph-store-protocol/manifest-direct.ttl and manifest-indirect.ttl)",
              "command": "python benchmarks/graph_store.py", "linkkb": linkkb.__version__,
              "pyoxigraph": pyoxigraph.__version__,
              "checks": "each test on an empty store; statuses as the manifest lists them; a GET's graph "
                        "isomorphic to the expected one, in the expected media type",
              "servers": servers}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
