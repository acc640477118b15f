"""Asks per second and latency of the HTTP service (``linkkb serve``): 1 and 8 clients, one client
beside a slow joint ask, and the server's CPU after an abandoned query.

Starts a real ``linkkb serve`` on loopback (an in-memory KB of the built-in household world), trains
each reasoner once through ``POST /train``, then for each number of clients drives ``POST /ask`` with
missing-one-style queries drawn from the world's observations (a random target role, the other pairs
known) from that many threads, each with its own keep-alive httpx client. A row ``1+joint`` measures
one such client while another keeps a slow joint ask (``--joint`` targets, near the server's budget of
value combinations) in flight the whole time: joint asks run in worker processes, so the simple asks
should not wait for it. Prints asks/s (all clients together, wall clock), p50 and p99 latency per
request as the client sees it, and the mean micro-batch size the server reports (asks per batched
predict round, from ``/metrics``).

Then sends a SPARQL query that never ends (a cartesian product), which the server stops at its
``--query-timeout``, and reports the CPU use of the server process and its workers over the second
that starts 2 s after the 503 (a query left running in a thread would keep a core at 100 %).

The clients run on the same machine as the server, so on a 2-core box they compete with it for CPU:
the figures are a lower bound on what a server on its own cores would do. Writes
docs/results/service.json and docs/results/service.txt.

    .venv/bin/python benchmarks/service.py                                 # cooccur, link-ar; 1 and 8 clients
    .venv/bin/python benchmarks/service.py --reasoners cooccur --clients 1,8,16 --seconds 20
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np

from client_threads import timed_clients

ROOT = Path(__file__).resolve().parent.parent
CARTESIAN = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l . ?m ?n2 ?o }"


def free_port() -> int:
    """A free TCP port on loopback."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def machine() -> str:
    """The CPU model and count, for the table's header."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} CPUs, {platform.system()} {platform.release()}"


def queries(n: int, seed: int = 0) -> list[dict]:
    """Missing-one queries from the built-in world's observations."""
    from linkkb.io.sources import builtin_observations

    rng = random.Random(seed)
    obs = builtin_observations()
    out = []
    for _ in range(n):
        o = rng.choice(obs)
        roles = sorted({r for r, _ in o.pairs})
        target = rng.choice(roles)
        known: dict[str, list[str]] = {}
        for r, v in o.pairs:
            if r != target:
                known.setdefault(r, []).append(v)
        out.append({"known": known, "target": target, "top_k": 5})
    return out


def drive(base: str, reasoner: str, clients: int, seconds: float, qs: list[dict]) -> dict:
    """``clients`` threads asking for ``seconds``; asks/s, p50/p99 ms, mean batch, errors."""
    lat: list[list[float]] = [[] for _ in range(clients)]
    errors: list[str] = []
    before: dict = {}

    def client(i: int, ready) -> None:
        rng = random.Random(i)
        with httpx.Client(base_url=base, timeout=60) as c:
            stop_at = ready()
            while time.perf_counter() < stop_at:
                q = dict(rng.choice(qs), reasoner=reasoner)
                t0 = time.perf_counter()
                r = c.post("/ask", json=q)
                lat[i].append(time.perf_counter() - t0)
                if r.status_code != 200:
                    errors.append(r.text)

    wall = timed_clients(clients, seconds, client, at_start=lambda: before.update(metrics(base)))
    after = metrics(base)
    all_lat = np.array([x for xs in lat for x in xs]) * 1000
    asks = after["asks"] - before["asks"]
    batches = max(1, after["batches"] - before["batches"])
    return {"asks": len(all_lat), "rate": len(all_lat) / wall, "p50": float(np.percentile(all_lat, 50)),
            "p99": float(np.percentile(all_lat, 99)), "batch": asks / batches, "errors": len(errors),
            "first_error": errors[0][:200] if errors else ""}


def beside_joint(base: str, reasoner: str, seconds: float, qs: list[dict], joint: list[str]) -> dict:
    """One client's asks while another keeps a slow joint ask in flight; also the joint asks' times."""
    done = threading.Event()
    joint_s: list[float] = []
    statuses: list[int] = []

    def slow() -> None:
        with httpx.Client(base_url=base, timeout=600) as c:
            while not done.is_set():
                t0 = time.perf_counter()
                r = c.post("/ask", json={"known": {}, "target": joint, "top_k": 3, "reasoner": reasoner})
                joint_s.append(time.perf_counter() - t0)
                statuses.append(r.status_code)

    t = threading.Thread(target=slow)
    t.start()
    time.sleep(0.5)                           # the joint ask is in flight
    m = drive(base, reasoner, 1, seconds, qs)
    done.set()
    t.join()
    m["joint_s"] = float(np.median(joint_s)) if joint_s else 0.0
    m["joint_status"] = sorted(set(statuses))
    return m


def metrics(base: str) -> dict:
    """Asks and batches so far, from /metrics."""
    text = httpx.get(base + "/metrics", timeout=60).text
    get = lambda name: float(re.search(rf"^{name} (\S+)$", text, re.M).group(1))  # noqa: E731
    return {"asks": get("linkkb_asks_total"), "batches": get("linkkb_ask_batches_total")}


def abandoned_query_cpu(base: str, pid: int) -> dict:
    """The server's CPU (itself and its workers, % of one core) over 1 s, 2 s after a query it stopped."""
    import psutil

    server = psutil.Process(pid)

    def cpu() -> float:
        total = 0.0
        for p in [server, *server.children(recursive=True)]:
            try:
                total += sum(p.cpu_times()[:2])
            except psutil.NoSuchProcess:
                pass
        return total

    t0 = time.perf_counter()
    r = httpx.get(base + "/sparql", params={"query": CARTESIAN}, timeout=600)
    answered = time.perf_counter() - t0
    time.sleep(2.0)
    before, w0 = cpu(), time.perf_counter()
    time.sleep(1.0)
    used = (cpu() - before) / (time.perf_counter() - w0)
    return {"status": r.status_code, "answered_s": round(answered, 2), "cpu_percent_2s_after": round(100 * used, 1),
            "workers_left": len(server.children(recursive=True))}


def start(args: argparse.Namespace, port: int) -> subprocess.Popen:
    """A real ``linkkb serve`` on loopback, healthy."""
    env = {**os.environ, "OMP_NUM_THREADS": str(args.threads)}
    env.pop("LINKKB_SERVE_TOKEN", None)
    proc = subprocess.Popen([sys.executable, "-m", "linkkb.app.cli", "serve", "--quiet", "--port", str(port),
                             "--reasoner", "cooccur", "--query-timeout", str(args.query_timeout)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    base = f"http://127.0.0.1:{port}"
    for _ in range(600):
        try:
            if httpx.get(base + "/health", timeout=1).status_code == 200:
                return proc
        except httpx.TransportError:
            time.sleep(0.2)
        if proc.poll() is not None:
            raise SystemExit(f"linkkb serve exited: {proc.stderr.read().decode()}")
    raise SystemExit("linkkb serve did not become healthy")


def measure(base: str, args: argparse.Namespace) -> list[dict]:
    """Every row of the table."""
    qs = queries(5000)
    rows = []
    for name in args.reasoners.split(","):
        t0 = time.perf_counter()
        httpx.post(base + "/train", json={"reasoner": name}, timeout=3600).raise_for_status()
        train_s = time.perf_counter() - t0
        drive(base, name, 2, 2.0, qs)                       # warm-up
        for n in [int(x) for x in args.clients.split(",")]:
            rows.append({"reasoner": name, "clients": str(n), "train_s": train_s,
                         **drive(base, name, n, args.seconds, qs)})
        rows.append({"reasoner": name, "clients": "1+joint", "train_s": train_s,
                     **beside_joint(base, name, args.seconds, qs, args.joint.split(","))})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reasoners", default="cooccur,link-ar")
    ap.add_argument("--clients", default="1,8", help="comma-separated numbers of concurrent clients")
    ap.add_argument("--seconds", type=float, default=10.0, help="measured seconds per row (after a warm-up)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads in the server (default 1)")
    ap.add_argument("--joint", default="room,location,material,shape", help="target roles of the slow joint ask")
    ap.add_argument("--query-timeout", type=float, default=10.0, help="the server's --query-timeout")
    ap.add_argument("--out", default=str(ROOT / "docs" / "results" / "service"), help="results path, no suffix")
    args = ap.parse_args()

    from linkkb.ontology.text import table

    port = free_port()
    base = f"http://127.0.0.1:{port}"
    load = os.getloadavg()
    proc = start(args, port)
    try:
        rows = measure(base, args)
        abandoned = abandoned_query_cpu(base, proc.pid)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    for r in rows:
        if r["errors"]:
            print(f"errors, first: {r['first_error']}", file=sys.stderr)
    head = (f"linkkb serve on loopback; {machine()}; load average before {load[0]:.1f}; torch threads "
            f"{args.threads}; {args.seconds:g} s a row; clients share the machine; 1+joint: one client while a "
            f"joint ask over {args.joint.replace(',', ' x ')} is in flight")
    body = table([[r["reasoner"], r["clients"], r["asks"], f"{r['rate']:.0f}", f"{r['p50']:.2f}", f"{r['p99']:.2f}",
                   f"{r['batch']:.1f}", r["errors"], f"{r['train_s']:.0f}",
                   f"{r['joint_s']:.2f}" if "joint_s" in r else ""] for r in rows],
                 ["reasoner", "clients", "asks", "asks/s", "p50 ms", "p99 ms", "mean batch", "errors", "train s",
                  "joint s"])
    tail = (f"abandoned query (a cartesian product, --query-timeout {args.query_timeout:g}): answered "
            f"{abandoned['status']} after {abandoned['answered_s']} s; server CPU 2 s after: "
            f"{abandoned['cpu_percent_2s_after']} % of a core; workers left: {abandoned['workers_left']}")
    text = "\n".join([head, body, tail])
    print(text)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".txt").write_text(text + "\n")
    out.with_suffix(".json").write_text(json.dumps({
        "command": "benchmarks/service.py " + " ".join(sys.argv[1:]), "machine": machine(),
        "load_average_before": round(load[0], 2), "seconds_per_row": args.seconds, "joint_targets": args.joint,
        "rows": [{k: v for k, v in r.items() if k != "first_error"} for r in rows],
        "abandoned_query": abandoned}, indent=2) + "\n")


if __name__ == "__main__":
    main()
