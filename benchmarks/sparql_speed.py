"""SPARQL over HTTP beside the engine's own server: ``linkkb serve`` /sparql and /ask against
``oxigraph serve`` on a copy of the same store, one client program, one run.

Builds a KB folder of the built-in household world (1,457 observations, 35,733 quads), trains the
asking reasoner into it (or copies ``--kb DIR``, where it was trained before, outside the timed run), copies its store for ``oxigraph serve --union-default-graph``, starts both
servers on loopback, and measures with the same httpx client threads (one keep-alive client each):

- ``trivial``: ``SELECT ?o WHERE { ?s ?p ?o } LIMIT 5`` by GET, 1 and 8 clients, on both servers;
- ``ask``: linkkb's ``POST /ask`` (missing-one queries, ``--reasoner``), 1 and 8 clients, against the
  same number of clients' trivial SELECT on ``oxigraph serve``;
- ``big``: ``SELECT * WHERE { ?s ?p ?o }`` as SPARQL JSON (about 9 MB): time to the first byte and to
  the last, median of ``--big-runs``, on both servers;
- ``slow``: ``--slow`` concurrent cartesian-product queries against linkkb (``--query-timeout``),
  while one client asks: the statuses and times of the slow ones, the most worker processes and
  SPARQL threads the server had meanwhile, the asks' p99, and the processes and CPU left after.

The clients share the machine with the servers (on a 2-core box they compete for CPU), so both
servers' rates are bounded by the client; the ratios are what the run compares. Writes
docs/results/sparql-speed.json and .txt.

    .venv/bin/python benchmarks/sparql_speed.py                    # link-ar, 8 s a row
    .venv/bin/python benchmarks/sparql_speed.py --reasoner cooccur --seconds 4
    .venv/bin/python benchmarks/sparql_speed.py --kb DIR      # DIR: the world with link-ar trained into it
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import psutil

from client_threads import timed_clients
from service import free_port, machine, queries

ROOT = Path(__file__).resolve().parent.parent
TRIVIAL = "SELECT ?o WHERE { ?s ?p ?o } LIMIT 5"
BIG = "SELECT * WHERE { ?s ?p ?o }"
CARTESIAN = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l . ?m ?n2 ?o }"


def load(clients: int, seconds: float, request) -> dict:
    """``clients`` threads calling ``request(client)`` for ``seconds``: rate, p50 / p99 ms, errors."""
    lat: list[list[float]] = [[] for _ in range(clients)]
    errors = [0]

    def run(i: int, ready) -> None:
        with httpx.Client(timeout=60) as c:
            stop_at = ready()
            while time.perf_counter() < stop_at:
                t0 = time.perf_counter()
                try:
                    ok = request(c, i)
                except httpx.HTTPError:
                    ok = False
                lat[i].append(time.perf_counter() - t0)
                errors[0] += not ok

    wall = timed_clients(clients, seconds, run)
    ms = np.array([x for xs in lat for x in xs] or [float("nan")]) * 1000
    return {"n": len(ms), "rate": len(ms) / wall, "p50": float(np.percentile(ms, 50)),
            "p99": float(np.percentile(ms, 99)), "errors": errors[0]}


def sparql_get(url: str, query: str):
    def request(c: httpx.Client, i: int) -> bool:
        return c.get(url, params={"query": query}, headers={"Accept": "application/sparql-results+json"}
                     ).status_code == 200
    return request


def first_and_last_byte(url: str, runs: int) -> dict:
    """Median seconds to the first byte and to the last of the big SELECT, and its size."""
    first, last, size = [], [], 0
    with httpx.Client(timeout=120) as c:
        for _ in range(runs):
            t0 = time.perf_counter()
            with c.stream("GET", url, params={"query": BIG}, headers={"Accept": "application/sparql-results+json"}) as r:
                it = r.iter_raw()
                size = len(next(it))
                first.append(time.perf_counter() - t0)
                size += sum(len(b) for b in it)
            last.append(time.perf_counter() - t0)
    return {"first_ms": 1000 * float(np.median(first)), "last_s": float(np.median(last)), "bytes": size}


def slow_burst(base: str, pid: int, n: int, qs: list[dict], reasoner: str, limit: float) -> dict:
    """``n`` concurrent never-ending queries (each with a ``timeout`` of ``limit`` s) while one client
    asks; what the server did meanwhile."""
    server = psutil.Process(pid)
    statuses: list[tuple[int, float, str]] = []
    done = threading.Event()
    peak = {"processes": 0, "threads": 0}

    def slow() -> None:
        t0 = time.perf_counter()
        try:
            r = httpx.get(base + "/sparql", params={"query": CARTESIAN, "timeout": str(limit)}, timeout=600)
            statuses.append((r.status_code, time.perf_counter() - t0, r.headers.get("retry-after", "")))
        except httpx.HTTPError as e:
            statuses.append((type(e).__name__, time.perf_counter() - t0, ""))

    def watch() -> None:
        while not done.is_set():
            try:
                children = server.children(recursive=True)
                live = [p for p in children if p.status() != psutil.STATUS_ZOMBIE]    # killed, not yet reaped: none
                peak["processes"] = max(peak["processes"], len(live))
                peak["with_zombies"] = max(peak.get("with_zombies", 0), len(children))
                names = [t for t in server.threads()]
                peak["threads"] = max(peak["threads"], len(names))
            except psutil.NoSuchProcess:
                pass
            time.sleep(0.05)

    watcher = threading.Thread(target=watch)
    watcher.start()
    threads = [threading.Thread(target=slow) for _ in range(n)]
    for t in threads:
        t.start()
    asks = load(1, 3.0, lambda c, i: c.post(base + "/ask", json=dict(qs[i % len(qs)], reasoner=reasoner)
                                            ).status_code == 200)
    for t in threads:
        t.join()
    done.set()
    watcher.join()
    time.sleep(2.0)
    before, w0 = sum(sum(p.cpu_times()[:2]) for p in [server, *server.children(recursive=True)]), time.perf_counter()
    time.sleep(1.0)
    after = sum(sum(p.cpu_times()[:2]) for p in [server, *server.children(recursive=True)])
    codes = [s for s, _, _ in statuses]
    alive = httpx.get(base + "/health", timeout=30).status_code == 200
    return {"alive_after": alive, "queries": n, "status_503": codes.count(503), "other_status": sorted(map(str, set(codes) - {503})),
            "at_once": sum(1 for s, t, ra in statuses if s == 503 and ra), "retry_after": sorted({ra for *_, ra in statuses}),
            "slowest_s": max(t for _, t, _ in statuses), "peak_worker_processes": peak["processes"], "peak_with_zombies": peak.get("with_zombies", 0),
            "peak_threads": peak["threads"], "ask_p99_ms": asks["p99"], "ask_p50_ms": asks["p50"], "asks": asks["n"],
            "processes_left": len(server.children(recursive=True)),
            "cpu_percent_after": round(100 * (after - before) / (time.perf_counter() - w0), 1)}


def wait_up(url: str, proc: subprocess.Popen, what: str) -> None:
    for _ in range(1200):
        if proc.poll() is not None:
            raise SystemExit(f"{what} exited: {proc.stderr.read().decode() if proc.stderr else ''}")
        try:
            httpx.get(url, timeout=1)
            return
        except httpx.TransportError:
            time.sleep(0.1)
    raise SystemExit(f"{what} did not start")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reasoner", default="link-ar", help="the reasoner /ask uses (trained into the KB first)")
    ap.add_argument("--seconds", type=float, default=8.0, help="measured seconds per row")
    ap.add_argument("--big-runs", type=int, default=5)
    ap.add_argument("--slow", type=int, default=50, help="concurrent slow queries")
    ap.add_argument("--query-timeout", type=float, default=3.0, help="the slow queries' own timeout parameter")
    ap.add_argument("--server-timeout", type=float, default=30.0, help="linkkb serve --query-timeout")
    ap.add_argument("--kb", type=Path, help="a KB folder of the household world with the --reasoner model "
                                            "stored (linkkb train --kb DIR): copied and used as it is, so no "
                                            "training runs in this benchmark")
    ap.add_argument("--out", default=str(ROOT / "docs" / "results" / "sparql-speed"))
    args = ap.parse_args()
    from linkkb import KnowledgeBase
    from linkkb.app.service import default_workers
    from linkkb.ontology.text import table
    sys.path.insert(0, str(ROOT / "tests"))
    from servers import oxigraph_binary

    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("LINKKB_SERVE_TOKEN", None)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "kb"
        if args.kb is not None:                                   # trained before, outside this run
            shutil.copytree(args.kb, folder, ignore=shutil.ignore_patterns("serve.json", "kb.lock"))
            if not (folder / "models" / args.reasoner).is_dir():
                raise SystemExit(f"error: {args.kb} holds no stored {args.reasoner} model; train it first: "
                                 f"linkkb train --kb {args.kb} --reasoner {args.reasoner}")
        else:
            KnowledgeBase.from_sources(path=folder).close()      # the built-in household world
            subprocess.run([sys.executable, "-m", "linkkb.app.cli", "train", "--kb", str(folder), "--reasoner",
                            args.reasoner, "--no-progress"], env=env, check=True, capture_output=True)
        shutil.copytree(folder / "oxigraph", Path(tmp) / "ox")
        lk_port, ox_port = free_port(), free_port()
        lk = subprocess.Popen([sys.executable, "-m", "linkkb.app.cli", "serve", "--quiet", "--kb", str(folder),
                               "--port", str(lk_port), "--reasoner", args.reasoner,
                               "--query-timeout", str(args.server_timeout)],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        ox = subprocess.Popen([oxigraph_binary(), "serve", "--location", str(Path(tmp) / "ox"), "--bind",
                               f"127.0.0.1:{ox_port}", "--union-default-graph"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        lk_base, ox_base = f"http://127.0.0.1:{lk_port}", f"http://127.0.0.1:{ox_port}"
        try:
            wait_up(lk_base + "/health", lk, "linkkb serve")
            wait_up(ox_base + "/", ox, "oxigraph serve")
            load_avg = os.getloadavg()[0]
            result = measure(args, lk_base, ox_base, lk.pid)
            load_after = os.getloadavg()[0]
        finally:
            for p in (lk, ox):
                p.terminate()
                p.wait(timeout=30)
    result.update(machine=machine(), load_before=load_avg, load_after=load_after, reasoner=args.reasoner,
                  seconds=args.seconds, trained_before=args.kb is not None, workers=default_workers(),
                  query_timeout=args.query_timeout)
    text = render(result, table)
    print(text)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".txt").write_text(text + "\n")
    out.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")


def measure(args: argparse.Namespace, lk_base: str, ox_base: str, lk_pid: int) -> dict:
    qs = queries(2000)
    ask = lambda c, i: c.post(lk_base + "/ask", json=dict(qs[(i * 7919 + int(time.perf_counter() * 1e6)) % len(qs)],  # noqa: E731
                                                         reasoner=args.reasoner)).status_code == 200
    load(2, 1.0, sparql_get(lk_base + "/sparql", TRIVIAL))          # warm-up
    load(2, 1.0, sparql_get(ox_base + "/query", TRIVIAL))
    load(2, 1.0, ask)
    rows = []
    for clients in (1, 8):
        ox = load(clients, args.seconds, sparql_get(ox_base + "/query", TRIVIAL))
        lk = load(clients, args.seconds, sparql_get(lk_base + "/sparql", TRIVIAL))
        asked = load(clients, args.seconds, ask)
        rows.append({"clients": clients, "oxigraph": ox, "linkkb": lk, "ask": asked})
    big = {"oxigraph": first_and_last_byte(ox_base + "/query", args.big_runs),
           "linkkb": first_and_last_byte(lk_base + "/sparql", args.big_runs)}
    slow = slow_burst(lk_base, lk_pid, args.slow, qs, args.reasoner, args.query_timeout)
    return {"rows": rows, "big": big, "slow": slow}


def render(r: dict, table) -> str:
    head = (f"linkkb serve /sparql and /ask beside oxigraph serve (same store copy, same httpx client); "
            f"{r['machine']}; load average {r['load_before']:.1f} before, {r['load_after']:.1f} after; "
            f"{r['seconds']:g} s a row; clients share "
            "the machine")
    body = []
    for row in r["rows"]:
        ox, lk, ask = row["oxigraph"], row["linkkb"], row["ask"]
        body.append([row["clients"], "trivial SELECT", "oxigraph serve", f"{ox['rate']:.0f}", f"{ox['p50']:.2f}",
                     f"{ox['p99']:.2f}", "1.00", ox["errors"]])
        body.append([row["clients"], "trivial SELECT", "linkkb serve", f"{lk['rate']:.0f}", f"{lk['p50']:.2f}",
                     f"{lk['p99']:.2f}", f"{lk['rate'] / ox['rate']:.2f}", lk["errors"]])
        body.append([row["clients"], f"/ask {r['reasoner']}", "linkkb serve", f"{ask['rate']:.0f}", f"{ask['p50']:.2f}",
                     f"{ask['p99']:.2f}", f"{ask['rate'] / ox['rate']:.2f}", ask["errors"]])
    t = table(body, ["clients", "request", "server", "per s", "p50 ms", "p99 ms", "x oxigraph SELECT", "errors"])
    big = "; ".join(f"{name}: first byte {b['first_ms']:.1f} ms, all {b['last_s']:.2f} s ({b['bytes'] / 1e6:.1f} MB)"
                    for name, b in r["big"].items())
    s = r["slow"]
    slow = (f"{s['queries']} concurrent cartesian COUNT queries (timeout={r['query_timeout']:g} each): "
            f"{s['status_503']} answered 503 ({s['at_once']} at once with Retry-After, the rest at their limit; "
            f"slowest {s['slowest_s']:.1f} s), other statuses {s['other_status'] or 'none'}; peak worker processes "
            f"{s['peak_worker_processes']}, peak server threads {s['peak_threads']}; one client's /ask meanwhile: "
            f"p50 {s['ask_p50_ms']:.1f} ms, p99 {s['ask_p99_ms']:.1f} ms ({s['asks']} asks); after: "
            f"{s['processes_left']} processes left, server CPU {s['cpu_percent_after']} % of a core")
    return "\n".join([head, t, "big SELECT (SPARQL JSON): " + big, slow])


if __name__ == "__main__":
    main()
