"""A remote store that misbehaves: peak memory and time to fail of ``linkkb`` commands against the
misbehaving HTTP server of ``tests/bad_endpoints.py`` (a real server on loopback), beside the same
command against a healthy, empty ``oxigraph serve`` (the interpreter's start and the command's own
work, which every row pays).

Each row is a fresh process: wall seconds, exit code, peak resident set size (``wait4``'s
ru_maxrss) and the first words of its error line. The store's timeout is ``--timeout`` seconds
(``LINKKB_SPARQL_TIMEOUT``); the target: RSS under 500 MB, and the command ends within its timeout
(plus the interpreter's start, the healthy row).

    python benchmarks/remote_limits.py [--timeout 10] [--json docs/results/remote-limits.json]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from run_record import run_fields, write_record

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

CASES = [("healthy (empty oxigraph serve)", None, "stats"), ("endless SELECT answer", "endless", "stats"),
         ("endless SELECT answer", "endless", "sparql"), ("endless graph (N-Triples)", "endless-nt", "export"),
         ("never answers", "silent", "stats"), ("200 text/html", "html", "stats"),
         ("redirect loop", "redirect", "stats")]
ARGS = {"stats": ["stats"], "sparql": ["sparql", "SELECT ?n WHERE { ?s ?p ?n }"], "export": ["export", "{tmp}/out.nq"]}


def run(endpoint: str, command: str, timeout: float, tmp: Path) -> dict:
    argv = [a.replace("{tmp}", str(tmp)) for a in ARGS[command]]
    env = {**os.environ, "LINKKB_SPARQL_TIMEOUT": str(timeout), "XDG_DATA_HOME": str(tmp / "xdg")}
    env.pop("LINKKB_HOME", None)
    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "linkkb", *argv, "--store", "sparql", "--endpoint", endpoint],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.stderr:
        proc.stderr.close()
    line = next((x for x in err.splitlines() if x.startswith("error:")), "")
    return {"seconds": round(seconds, 2), "code": proc.returncode, "rss_mb": round(usage.ru_maxrss / 1024, 1),
            "error": line[:160], "traceback": "Traceback" in err}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timeout", type=float, default=10.0)
    p.add_argument("--json", default="docs/results/remote-limits.json")
    args = p.parse_args()
    from bad_endpoints import bad_endpoint
    from servers import oxigraph_serve

    from linkkb.ontology.text import table

    rows = []
    with tempfile.TemporaryDirectory() as tmp, bad_endpoint() as bad, oxigraph_serve(Path(tmp) / "ox") as healthy:
        for what, mode, command in CASES:
            endpoint = healthy + "/query" if mode is None else f"{bad}/{mode}/query"
            rows.append({"endpoint": what, "command": f"linkkb {command}", **run(endpoint, command, args.timeout, Path(tmp))})
    print(table([[r["endpoint"], r["command"], f"{r['seconds']:.2f}", r["code"], f"{r['rss_mb']:.0f}",
                  "yes" if r["traceback"] else "no", r["error"][:70]] for r in rows],
                ["endpoint", "command", "s", "exit", "peak RSS MB", "traceback", "error line"]))
    worst = max(r["rss_mb"] for r in rows)
    print(f"\npeak RSS at most {worst:.0f} MB (target < 500); store timeout {args.timeout:g} s")
    write_record(args.json, {"benchmark": "remote_limits", "timeout_s": args.timeout, **run_fields(), "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
