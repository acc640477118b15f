"""Importing into a remote SPARQL store: ``linkkb import`` against one plain Graph Store Protocol POST
of the same N-Quads, side by side in one run, each into a fresh ``oxigraph serve`` on loopback.

Rows, for the built-in household world repeated ``--copies`` times (as new objects):

- ``GSP POST (httpx)``: the N-Quads that linkkb writes for the data, as one POST to ``/store``
  (``Content-Type: application/n-quads``), timed from the first byte sent to the answer;
- ``kb.import_file (Python)``: ``kb.import_file(JSONL)`` on ``KnowledgeBase("link",
  store=SparqlStore(..., gsp=...))`` (made before the clock starts): read, validate, check for
  observations already held, write;
- ``linkkb import (CLI)``: the command as a user runs it, a fresh process (interpreter start included;
  the package's bytecode compiled first, as an installed package has it).

The ratios are to the POST of the same run; the target is at most 1.5. Medians of ``--repeats`` runs,
the order of the rows rotating between runs.

    python benchmarks/remote_import.py [--copies 1 5] [--repeats 3] [--json docs/results/remote-import.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from run_record import compile_package

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import Observation, write_jsonl
from linkkb.ontology.text import table
from linkkb.io.sources import builtin_observations
from linkkb.store.remote import SparqlStore

TARGET = 1.5


def oxigraph_binary() -> str:
    here = Path(sys.executable).with_name("oxigraph")
    found = str(here) if here.exists() else shutil.which("oxigraph")
    if not found:
        raise SystemExit("the oxigraph server binary is not installed (pip install oxigraph)")
    return found


class Server:
    """``oxigraph serve`` in a fresh folder on a free loopback port."""

    def __init__(self, root: Path) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.folder = Path(tempfile.mkdtemp(dir=root))
        self.proc = subprocess.Popen([oxigraph_binary(), "serve", "--location", str(self.folder), "--bind",
                                      f"127.0.0.1:{port}", "--union-default-graph"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                httpx.get(self.url + "/", timeout=1)
                return
            except httpx.TransportError:
                time.sleep(0.05)
        raise SystemExit("oxigraph serve did not start")

    def count(self) -> int:
        r = httpx.post(self.url + "/query", data={"query": "SELECT (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } }"},
                       headers={"Accept": "application/sparql-results+json"}, timeout=600)
        return int(r.json()["results"]["bindings"][0]["n"]["value"])

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=30)
        shutil.rmtree(self.folder, ignore_errors=True)


def data(copies: int, root: Path) -> tuple[Path, Path, int]:
    """The world ``copies`` times as JSONL, and the N-Quads linkkb writes for it (an in-memory
    import exported), with the observation count."""
    base = builtin_observations()
    obs = [Observation(o.pairs, f"{k}-{o.object_id}", f"{k}-{o.instance_id}", o.time, o.source)
           for k in range(copies) for o in base]
    jsonl, nq = root / f"world-x{copies}.jsonl", root / f"world-x{copies}.nq"
    write_jsonl(jsonl, obs)
    kb = KnowledgeBase("link")
    kb.import_file(jsonl)
    kb.export(nq)
    return jsonl, nq, len(obs)


def post(server: Server, nq: Path) -> float:
    with httpx.Client(timeout=600) as c, nq.open("rb") as f:
        t = time.perf_counter()
        r = c.post(server.url + "/store", content=iter(lambda: f.read(1 << 20), b""),
                   headers={"Content-Type": "application/n-quads"})
        seconds = time.perf_counter() - t
    r.raise_for_status()
    return seconds


def api(server: Server, jsonl: Path) -> float:
    store = SparqlStore(server.url + "/query", gsp=server.url + "/store", timeout=600)
    kb = KnowledgeBase("link", store=store)
    t = time.perf_counter()
    kb.import_file(jsonl)
    seconds = time.perf_counter() - t
    kb.close()
    return seconds


def cli(server: Server, jsonl: Path) -> float:
    cmd = [sys.executable, "-m", "linkkb", "import", str(jsonl), "--store", "sparql", "--endpoint",
           server.url + "/query", "--gsp-endpoint", server.url + "/store"]
    env = {**os.environ, "LINKKB_HOME": str(server.folder / "home")}       # kb.json of the store: not ours
    t = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - t
    if out.returncode != 0:
        raise SystemExit(f"linkkb import failed: {out.stderr.strip()}")
    return seconds


ROWS = {"GSP POST (httpx)": post, "kb.import_file (Python)": api, "linkkb import (CLI)": cli}


def measure(copies: int, repeats: int, root: Path) -> dict:
    jsonl, nq, n = data(copies, root)
    times: dict[str, list[float]] = {name: [] for name in ROWS}
    triples = 0
    for rep in range(repeats):
        names = list(ROWS)
        names = names[rep % len(names):] + names[:rep % len(names)]
        for name in names:
            server = Server(root)
            try:
                times[name].append(ROWS[name](server, nq if name.startswith("GSP") else jsonl))
                triples = server.count() if name.startswith("GSP") else triples
            finally:
                server.stop()
    med = {name: statistics.median(ts) for name, ts in times.items()}
    base = med["GSP POST (httpx)"]
    return {"copies": copies, "observations": n, "triples": triples, "nquads_bytes": nq.stat().st_size,
            "repeats": repeats, "seconds": times,
            "rows": [{"path": name, "median_s": round(s, 3), "ratio_to_post": round(s / base, 2)}
                     for name, s in med.items()]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--copies", type=int, nargs="+", default=[1, 5])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", default="docs/results/remote-import.json")
    args = p.parse_args()
    compile_package()
    with tempfile.TemporaryDirectory() as tmp:
        results = [measure(c, args.repeats, Path(tmp)) for c in args.copies]
    rows = [[r["observations"], r["triples"], row["path"], f"{row['median_s']:.2f}", f"{row['ratio_to_post']:.2f}"]
            for r in results for row in r["rows"]]
    print(table(rows, ["observations", "triples", "path", "median s", "x POST"]))
    worst = max(row["ratio_to_post"] for r in results for row in r["rows"] if "Python" in row["path"])
    print(f"\nkb.import_file / GSP POST: at most {worst:.2f} (target <= {TARGET})")
    out = {"benchmark": "remote_import", "target_ratio": TARGET, "python": platform.python_version(),
           "machine": platform.machine(), "cpus": os.cpu_count(), "oxigraph": _oxigraph_version(),
           "command": " ".join([Path(sys.argv[0]).as_posix(), *sys.argv[1:]]), "results": results}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.json}")
    return 0


def _oxigraph_version() -> str:
    out = subprocess.run([oxigraph_binary(), "--version"], capture_output=True, text=True)
    return out.stdout.strip()


if __name__ == "__main__":
    sys.exit(main())
