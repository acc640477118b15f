"""`linkkb import` at scale, as a user runs it, beside raw pyoxigraph ``bulk_load`` of the same N-Quads.

For each size (observations of the household world's generator, ``scale.stream_world``) it writes the
JSON Lines file and the N-Quads that the import writes (``linkkb.io.ingest.nquads``; untimed), then runs
each case as its own process, one after the other, and measures that process: wall seconds, CPU
seconds (user + system, its threads included) and peak resident set size (``wait4``'s ru_maxrss):

- ``linkkb import FILE --kb DIR``: into a new KB folder on disk (the row the README quotes);
- ``linkkb import FILE``: into an in-memory KB (discarded at exit);
- raw ``Store(path).bulk_load`` of the N-Quads into a fresh on-disk store, and ``Store().bulk_load``
  in memory, each in a bare ``python -c`` process (so both sides pay an interpreter start).

The ratio is the import's rate over raw on-disk ``bulk_load``'s, per wall second and per CPU second.
The on-disk pair runs first, one right after the other (``--cases`` picks cases).
Prints a table; ``--out`` writes it as .txt and the numbers as .json. Run through ``scale.py --import``.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RAW = ("import sys, pyoxigraph as ox\n"
       "s = ox.Store(sys.argv[1]) if sys.argv[1] != '-' else ox.Store()\n"
       "s.bulk_load(path=sys.argv[2], format=ox.RdfFormat.N_QUADS, lenient=True)\n"
       "s.flush() if sys.argv[1] != '-' else None\n"
       "print(len(s))\n")


def machine() -> str:
    """CPU model, cores, memory and load: the machine the numbers come from."""
    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
        mem = next(int(x.split()[1]) for x in Path("/proc/meminfo").read_text().splitlines()
                   if x.startswith("MemTotal:"))
        memory = f", {mem / 2**20:.0f} GiB RAM"
    except (OSError, StopIteration):
        memory = ""
    return f"{model}, {os.cpu_count()} cores{memory}, load average {os.getloadavg()[0]:.1f}"


def measure(cmd: list[str]) -> dict:
    """Run ``cmd``; its wall s, CPU s and peak RSS (bytes). Raises if it fails."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    out, err = proc.stdout.read(), proc.stderr.read()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])} ... failed ({proc.returncode}): {err.decode()[-2000:]}")
    return {"s": wall, "cpu": usage.ru_utime + usage.ru_stime, "peak": usage.ru_maxrss * 1024,
            "stdout": out.decode()[-400:]}


def prepare(n: int, tmp: Path) -> tuple[Path, Path]:
    """The JSONL file of n observations and the N-Quads the import writes of it."""
    from linkkb import KnowledgeBase
    from linkkb.io.ingest import located, nquads
    from linkkb.ontology.jsonl import observation_to_json
    from scale import stream_world

    jsonl, nq = tmp / f"world-{n}.jsonl", tmp / f"world-{n}.nq"
    with open(jsonl, "w") as f:
        for o in stream_world(n):
            f.write(json.dumps(observation_to_json(o)) + "\n")
    with open(nq, "w") as f:
        f.writelines(nquads(KnowledgeBase("link").facts, located([jsonl]), source="scale"))
    return jsonl, nq


#: The cases by short name (``--cases``), in the order they run.
CASES = {"disk": "linkkb import --kb DIR (on disk)", "raw-disk": "raw Store(path).bulk_load (on disk)",
         "memory": "linkkb import (in memory)", "raw-memory": "raw Store().bulk_load (in memory)"}


def run_size(n: int, tmp: Path, save=lambda partial: None, only: tuple[str, ...] = tuple(CASES)) -> dict:
    """The cases at one size (fresh targets each); ``save`` gets the results so far after each."""
    jsonl, nq = prepare(n, tmp)
    cli = [sys.executable, "-m", "linkkb.app.cli", "import", str(jsonl)]
    commands = {"disk": cli + ["--kb", str(tmp / "kb")], "memory": cli,
                "raw-disk": [sys.executable, "-c", RAW, str(tmp / "raw"), str(nq)],
                "raw-memory": [sys.executable, "-c", RAW, "-", str(nq)]}
    cases = {CASES[k]: commands[k] for k in CASES if k in only}
    out: dict = {"n": n, "nquads_bytes": nq.stat().st_size}
    for name, cmd in cases.items():
        print(f"  {n:,}: {name} ...", file=sys.stderr, flush=True)
        out[name] = measure(cmd)
        print(f"    {out[name]['s']:.1f} s, {out[name]['peak'] / 2**30:.2f} GiB", file=sys.stderr, flush=True)
        for target in ("kb", "raw"):
            shutil.rmtree(tmp / target, ignore_errors=True)
        save(out)
    return out


def table_rows(results: list[dict]) -> list[list[str]]:
    rows = []
    for r in results:
        base = r.get(CASES["raw-disk"])
        for name in [k for k in r if isinstance(r[k], dict)]:
            m = r[name]
            rows.append([f"{r['n']:,}", name, f"{m['s']:.1f}", f"{m['cpu']:.1f}", f"{m['peak'] / 2**30:.2f}",
                         f"{r['n'] / m['s']:,.0f}", f"{base['s'] / m['s']:.2f}" if base else "-",
                         f"{base['cpu'] / m['cpu']:.2f}" if base else "-"])
    return rows


def main(sizes: list[int], out: Path | None, only: tuple[str, ...] = tuple(CASES)) -> None:
    from linkkb.ontology.text import table

    head = f"benchmarks/scale.py --import: {machine()} (at start; a shared machine)"
    results: list[dict] = []

    def save(partial: dict) -> None:            # after every case: a long run that stops keeps its rows
        if out is not None:
            out.with_suffix(".json").write_text(json.dumps({"machine": head, "partial": True,
                                                            "results": results + [partial]}, indent=1) + "\n")

    for n in sizes:
        with tempfile.TemporaryDirectory(prefix="linkkb-scale-import-") as tmp:
            print(f"{n:,} observations", file=sys.stderr, flush=True)
            results.append(run_size(n, Path(tmp), save, only))
            print(json.dumps(results[-1]), file=sys.stderr, flush=True)
    text = "\n".join([head, f"load average at the end {os.getloadavg()[0]:.1f}", "",
                      table(table_rows(results), ["observations", "path", "wall s", "cpu s", "peak RSS GiB",
                                                  "obs/s", "rate / raw on-disk bulk_load (wall)", "(cpu)"])])
    print(text)
    if out is not None:
        out.with_suffix(".txt").write_text(text + "\n")
        out.with_suffix(".json").write_text(json.dumps({"machine": head, "results": results}, indent=1) + "\n")
