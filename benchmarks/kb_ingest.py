"""Ingest speed, memory and query time of the KB stores, on generated LINK-schema observations.

For 10k, 100k and 1M observations (about 24 triples each) and each store, a fresh subprocess
generates the observations, measures its resident memory, ingests them with ``KnowledgeBase.observe``
(validation, quads, one transaction), measures memory again, and times a SPARQL query that counts
wet objects per room. rdflib's memory store runs only up to 100k (it costs about 1 KB per triple);
Oxigraph on disk only at 10k (its transactional load on RocksDB is slow; use it for persistence).

    python benchmarks/kb_ingest.py            # 10k, 100k, 1M
    python benchmarks/kb_ingest.py --quick    # 10k only (smoke test)
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

SIZES = (10_000, 100_000, 1_000_000)
STORES = {"oxigraph": max(SIZES), "memory": 100_000, "oxigraph-disk": 10_000}   # store -> largest size run

QUERY = """SELECT ?room (COUNT(DISTINCT ?obj) AS ?objects) WHERE {
  GRAPH <urn:linkkb:observed> { ?s lk:dampness <https://w3id.org/linkkb/value/dampness/wet> ;
                                   lk:room ?room ; lk:ofObject ?obj } } GROUP BY ?room"""


def rss() -> int:
    """Resident set size of this process in bytes (Linux), after giving freed heap back to the OS."""
    gc.collect()
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def generate(n: int, seed: int = 0):
    """n observations of n/10 objects: one value per single-valued role, 1-2 per multi-valued role."""
    import numpy as np

    from linkkb.ontology import Observation, load_schema

    schema = load_schema("link")
    rng = np.random.default_rng(seed)
    roles = [(r.name, r.values, r.multi_valued) for r in schema.roles if r.name != "fullness"]
    picks = {name: rng.integers(0, len(values), size=(n, 2)) for name, values, _ in roles}
    two = rng.random(n) < 0.4
    out = []
    for i in range(n):
        pairs = []
        for name, values, multi in roles:
            a, b = picks[name][i]
            pairs.append((name, values[a]))
            if multi and two[i] and b != a:
                pairs.append((name, values[b]))
        out.append(Observation(tuple(pairs), str(i // 10), str(i)))
    return out


def run_case(store: str, n: int) -> dict:
    """One measurement, in this (fresh) process."""
    from linkkb import KnowledgeBase

    observations = generate(n)
    tmp = tempfile.mkdtemp(prefix="linkkb-bench-") if store == "oxigraph-disk" else None
    kb = KnowledgeBase("link", store="oxigraph" if store == "oxigraph-disk" else store, path=tmp)
    kb.observe(observations[:10])                       # warm up lookups and the store
    before = rss()
    start, cpu = time.perf_counter(), time.process_time()
    kb.observe(observations[10:])
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    memory = rss() - before             # the observations stay alive: only the store's growth counts
    del observations
    triples = kb.store.count()
    times = []
    for _ in range(3):
        t = time.perf_counter()
        rows = kb.sparql(QUERY)
        times.append(time.perf_counter() - t)
    if tmp:
        kb.close()
        size = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(tmp) for f in fs)
    else:
        size = 0
    return {"store": store, "n": n, "seconds": seconds, "rate": (n - 10) / seconds, "cpu_rate": (n - 10) / cpu, "triples": triples,
            "bytes_per_triple": memory / triples, "disk_bytes_per_triple": size / triples,
            "query_s": statistics.median(times), "rooms": len(rows)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="10k observations only")
    p.add_argument("--case", nargs=2, metavar=("STORE", "N"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case[0], int(args.case[1]))))
        return
    sizes = SIZES[:1] if args.quick else SIZES
    results = []
    for n in sizes:
        for store, largest in STORES.items():
            if n > largest:
                continue
            out = subprocess.run([sys.executable, __file__, "--case", store, str(n)], capture_output=True, text=True)
            if out.returncode != 0:
                print(f"{store} {n}: failed\n{out.stderr[-2000:]}", file=sys.stderr)
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            results.append(r)
            print(f"  {store:<14} {n:>9,}  {r['rate']:>9,.0f} obs/s", file=sys.stderr)
    print(f"{'store':<14} {'observations':>12} {'triples':>11} {'ingest obs/s':>12} {'obs/cpu-s':>10} {'s':>7} "
          f"{'RSS B/triple':>12} {'disk B/triple':>13} {'wet/room query s':>16}")
    for r in results:
        disk = f"{r['disk_bytes_per_triple']:.0f}" if r["disk_bytes_per_triple"] else "-"
        print(f"{r['store']:<14} {r['n']:>12,} {r['triples']:>11,} {r['rate']:>12,.0f} {r['cpu_rate']:>10,.0f} {r['seconds']:>7.1f} "
              f"{r['bytes_per_triple']:>12.0f} {disk:>13} {r['query_s']:>16.3f}")
    print(f"(obs/s: wall clock; obs/cpu-s: per second of this process's CPU time, all threads. "
          f"cpu cores: {os.cpu_count()}, load average at end: {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
