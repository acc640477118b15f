"""DEV question: how many observations should one Oxigraph ``bulk_load`` call of a staged import take
(``linkkb.io.ingest.FIRST_PIECES`` / ``BULK_PIECES``)? Fewer, larger calls let the bulk loader build more batches at once
(faster on two cores) and hold them all in memory (a larger peak).

Each row is a fresh process: ``KnowledgeBase.import_file`` of the household world's generator into a
new KB folder (the one import path, staged) with the piece size patched, beside raw pyoxigraph
``Store(path).bulk_load(path=...)`` of the same N-Quads. Wall and CPU seconds, peak RSS (ru_maxrss).

    .venv/bin/python experiments/import_pieces_dev.py --sizes 100000 --pieces 25000,50000,1000000000
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))


def one(mode: str, src: Path, nq: Path, folder: Path) -> dict:
    """One measured import in this process: ``raw``, or a piece size."""
    import shutil

    target = folder / "target"
    shutil.rmtree(target, ignore_errors=True)
    r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    if mode == "raw":
        import pyoxigraph as ox

        ox.Store(str(target)).bulk_load(path=str(nq), format=ox.RdfFormat.N_QUADS)
    else:
        import linkkb.io.ingest as ingest
        from linkkb import KnowledgeBase

        if mode != "default":               # every call of the given size; "default": as shipped
            ingest.FIRST_PIECES = ingest.BULK_PIECES = int(mode)
        with KnowledgeBase(path=target, read_only=False) as kb:
            kb.import_file(src)
    wall, r1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF)
    return {"mode": mode, "wall_s": wall, "cpu_s": r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime,
            "peak_gib": r1.ru_maxrss / 2**20}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="100000")
    ap.add_argument("--pieces", default="25000,50000,1000000000")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", default="experiments/import-pieces-dev")
    ap.add_argument("--one", nargs=4, metavar=("MODE", "SRC", "NQ", "DIR"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(a.one[0], Path(a.one[1]), Path(a.one[2]), Path(a.one[3]))))
        return
    rows = []
    with tempfile.TemporaryDirectory(dir=os.environ.get("TMPDIR")) as tmp:
        for n in map(int, a.sizes.split(",")):
            from scale_import import prepare        # the JSONL and the N-Quads, as benchmarks/scale.py

            src, nq = prepare(n, Path(tmp))
            for _ in range(a.repeats):
                for mode in ["raw"] + a.pieces.split(","):
                    out = subprocess.run([sys.executable, __file__, "--one", mode, str(src), str(nq), tmp],
                                         capture_output=True, text=True, check=True).stdout
                    rows.append({"observations": n, **json.loads(out.strip().splitlines()[-1])})
                    print(rows[-1], file=sys.stderr, flush=True)
    lines = [f"{'observations':>12}  {'bulk_load call':>16}  {'wall s':>7}  {'cpu s':>6}  {'peak GiB':>8}  {'raw/this (wall)':>15}"]
    for r in rows:
        raw = next(x for x in rows if x["observations"] == r["observations"] and x["mode"] == "raw")
        what = {"raw": "raw bulk_load", "default": "as shipped"}.get(r["mode"]) or (
            f"{int(r['mode']):,} obs" if int(r["mode"]) < 10**8 else "one call")
        lines.append(f"{r['observations']:>12,}  {what:>16}  {r['wall_s']:>7.1f}  {r['cpu_s']:>6.1f}  {r['peak_gib']:>8.2f}  "
                     f"{raw['wall_s'] / r['wall_s']:>15.2f}")
    text = f"command: experiments/import_pieces_dev.py --sizes {a.sizes} --pieces {a.pieces} --repeats {a.repeats}\n" \
           f"load average at the end: {os.getloadavg()[0]:.1f} (2-core VM)\n" + "\n".join(lines)
    print(text)
    Path(a.out + ".txt").write_text(text + "\n")
    Path(a.out + ".json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
