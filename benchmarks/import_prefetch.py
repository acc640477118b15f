"""Streaming import with and without the N-Quads helper thread, beside raw pyoxigraph ``bulk_load``.

``linkkb.bulk.import_observations`` makes the N-Quads of the observations (JSON parsing, validation,
encoding: Python) while Oxigraph's ``load`` parses and inserts them (Rust, GIL released). With
``prefetch`` the Python work runs in a helper thread, overlapped with the store's; without it, the
two take turns. One process, the three cases interleaved (``--repeats`` rounds), best of the rounds:

    nice -n 10 .venv/bin/python benchmarks/import_prefetch.py --n 100000
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=100_000, help="observations (default 100,000)")
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()

    import pyoxigraph as ox

    from linkkb import KnowledgeBase
    from linkkb.bulk import import_observations, iter_jsonl, nquads
    from linkkb.ontology.jsonl import observation_to_json
    from linkkb.ontology.text import table
    from scale import stream_world

    load_start = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="linkkb-prefetch-") as tmp:
        path, nq = Path(tmp) / "world.jsonl", Path(tmp) / "world.nq"
        with open(path, "w") as f:
            for o in stream_world(args.n):
                f.write(json.dumps(observation_to_json(o)) + "\n")
        with open(nq, "w") as f:                                  # the text the import writes
            f.writelines(nquads(KnowledgeBase("link"), iter_jsonl(path), source="scale"))
        cases = {"import, prefetch on": True, "import, prefetch off": False, "raw pyoxigraph bulk_load": None}
        best: dict[str, tuple[float, float]] = {}
        for _ in range(args.repeats):
            for name, prefetch in cases.items():
                t, c = time.perf_counter(), time.process_time()
                if prefetch is None:
                    store = ox.Store()
                    store.bulk_load(path=str(nq), format=ox.RdfFormat.N_QUADS)
                else:
                    store = KnowledgeBase("link")
                    import_observations(store, iter_jsonl(path), source="scale", prefetch=prefetch)
                w, cpu = time.perf_counter() - t, time.process_time() - c
                del store
                print(f"  {name}: {w:.1f} s ({cpu:.1f} CPU-s)", file=sys.stderr, flush=True)
                best[name] = min(best.get(name, (w, cpu)), (w, cpu))
    bl = best["raw pyoxigraph bulk_load"]
    rows = [[name, f"{w:.1f}", f"{c:.1f}", f"{args.n / w:,.0f}", f"{args.n / c:,.0f}", f"{bl[0] / w:.2f}", f"{bl[1] / c:.2f}"]
            for name, (w, c) in best.items()]
    print(f"benchmarks/import_prefetch.py: {args.n:,} observations, {os.cpu_count()} CPUs, load average "
          f"{load_start:.1f} at start, {os.getloadavg()[0]:.1f} at end (shared machine); best of {args.repeats}")
    print(table(rows, ["case", "wall s", "CPU s", "obs/s", "obs per CPU-s", "rate / bulk_load's (wall)", "(cpu)"]))


if __name__ == "__main__":
    main()
