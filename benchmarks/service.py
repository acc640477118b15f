"""Asks per second and latency of the HTTP service (``linkkb serve``) for 1 and 8 concurrent clients.

Starts a real ``linkkb serve`` on loopback (an in-memory KB of the built-in household world), trains
each reasoner once through ``POST /train``, then for each number of clients drives ``POST /ask`` with
missing-one-style queries drawn from the world's observations (a random target role, the other pairs
known) from that many threads, each with its own keep-alive httpx client. Prints asks/s (all
clients together, wall clock), p50 and p99 latency per request as the client sees it, and the mean
micro-batch size the server reports (asks per batched predict round, from ``/metrics``).

The clients run on the same machine as the server, so on a 2-core box they compete with it for CPU:
the figures are a lower bound on what a server on its own cores would do.

    .venv/bin/python benchmarks/service.py                                 # cooccur, link-ar; 1 and 8 clients
    .venv/bin/python benchmarks/service.py --reasoners link-ar --clients 1,8,16 --seconds 20
"""

from __future__ import annotations

import argparse
import os
import random
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from servers import free_port, stop  # noqa: E402


def queries(n: int, seed: int = 0) -> list[dict]:
    from linkkb.sources import builtin_observations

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
    lat: list[list[float]] = [[] for _ in range(clients)]
    errors: list[str] = []
    stop_at = [0.0]
    start = threading.Barrier(clients + 1)

    def client(i: int) -> None:
        rng = random.Random(i)
        with httpx.Client(base_url=base, timeout=30) as c:
            start.wait()
            while time.perf_counter() < stop_at[0]:
                q = dict(rng.choice(qs), reasoner=reasoner)
                t0 = time.perf_counter()
                r = c.post("/ask", json=q)
                lat[i].append(time.perf_counter() - t0)
                if r.status_code != 200:
                    errors.append(r.text)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(clients)]
    for t in threads:
        t.start()
    before = metrics(base)
    stop_at[0] = time.perf_counter() + seconds
    t0 = time.perf_counter()
    start.wait()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    after = metrics(base)
    all_lat = np.array([x for xs in lat for x in xs]) * 1000
    asks = after["asks"] - before["asks"]
    batches = max(1, after["batches"] - before["batches"])
    return {"asks": len(all_lat), "rate": len(all_lat) / wall, "p50": float(np.percentile(all_lat, 50)),
            "p99": float(np.percentile(all_lat, 99)), "batch": asks / batches, "errors": len(errors),
            "first_error": errors[0][:200] if errors else ""}


def metrics(base: str) -> dict:
    text = httpx.get(base + "/metrics", timeout=30).text
    get = lambda name: float(re.search(rf"^{name} (\S+)$", text, re.M).group(1))  # noqa: E731
    return {"asks": get("linkkb_asks_total"), "batches": get("linkkb_ask_batches_total")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reasoners", default="cooccur,link-ar")
    ap.add_argument("--clients", default="1,8", help="comma-separated numbers of concurrent clients")
    ap.add_argument("--seconds", type=float, default=10.0, help="measured seconds per row (after a warm-up)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads in the server (default 1)")
    args = ap.parse_args()

    port = free_port()
    base = f"http://127.0.0.1:{port}"
    env = {**os.environ, "OMP_NUM_THREADS": str(args.threads)}
    proc = subprocess.Popen([sys.executable, "-m", "linkkb.app.cli", "serve", "--port", str(port),
                             "--reasoner", "cooccur"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        for _ in range(600):
            try:
                if httpx.get(base + "/health", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                time.sleep(0.2)
            if proc.poll() is not None:
                raise SystemExit(f"linkkb serve exited: {proc.stderr.read().decode()}")
        qs = queries(5000)
        rows = []
        load = os.getloadavg()
        for name in args.reasoners.split(","):
            t0 = time.perf_counter()
            r = httpx.post(base + "/train", json={"reasoner": name}, timeout=1800)
            r.raise_for_status()
            train_s = time.perf_counter() - t0
            drive(base, name, 2, 2.0, qs)                       # warm-up
            for n in [int(x) for x in args.clients.split(",")]:
                m = drive(base, name, n, args.seconds, qs)
                rows.append([name, n, m["asks"], f"{m['rate']:.0f}", f"{m['p50']:.2f}", f"{m['p99']:.2f}",
                             f"{m['batch']:.1f}", m["errors"], f"{train_s:.0f}"])
                if m["errors"]:
                    print(f"errors, first: {m['first_error']}", file=sys.stderr)
    finally:
        stop(proc)
    from linkkb.ontology.text import table

    print(f"linkkb serve on loopback, {os.cpu_count()} CPUs, load average before {load[0]:.1f}, "
          f"torch threads {args.threads}, {args.seconds:.0f} s a row; clients share the machine")
    print(table(rows, ["reasoner", "clients", "asks", "asks/s", "p50 ms", "p99 ms", "mean batch", "errors",
                       "train s"]))


if __name__ == "__main__":
    main()
