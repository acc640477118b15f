"""Object memory in a new process: the first ``linkkb find`` / ``linkkb ask --object`` on a KB folder,
repeated calls in one process, and folding new observations into the stored state.

For each size (objects x sightings of a temporal household world, copied under new ids) the script
builds a KB folder, keeps object memory's state with ``linkkb train --reasoner persistence``, then
times, each in a fresh process and as a whole process (interpreter start included): ``linkkb find``
and ``linkkb ask --object`` (median of ``--repeats``), then once each ``find`` with part of the kept
state removed: the summary and the kept static answers (computed from the observation arrays and
kept again), and the observation arrays (the one SPARQL scan of the store). In one process it
times the first ``kb.find`` (reading the stored state), repeated ``kb.find`` and object asks
(medians), and the time ``kb.observe`` spends folding 1,000 new observations into the memory and
its stored state (arrays, summary, kept answers). The package's bytecode is compiled first, as an
installed package has it. Targets: whole process <= 1.5 s at 100k observations, repeated find <=
30 ms, object ask <= 1 ms, fold of 1,000 <= 1 s. Timings are wall clock on whatever machine runs
it (say which: ``LINKKB_MACHINE``); the load average is recorded with each size.

    .venv/bin/python benchmarks/memory_cold_start.py --json docs/results/object-memory-cold-start.json
    .venv/bin/python benchmarks/memory_cold_start.py --sizes 10x100 --repeats 1      # a quick look
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from object_memory import median_ms, world
from run_record import compile_package

from linkkb.knowledge_base import KnowledgeBase

SIZES = ("10x100", "100x100", "1000x100")
FOLD = 1000


def whole(cmd: list[str], repeats: int, runs: list[float] | None = None) -> float:
    """Median seconds of a whole ``linkkb`` process (each run appended to ``runs``)."""
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "linkkb", *cmd], capture_output=True, text=True)
        out.append(time.perf_counter() - t)
        if r.returncode:
            raise SystemExit(f"{' '.join(cmd)} failed: {r.stderr.strip()}")
    if runs is not None:
        runs.extend(out)
    return statistics.median(out)


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def one_size(spec: str, root: Path, repeats: int) -> dict:
    from linkkb.facts import observed as state
    from linkkb.memory import kept, summary
    from linkkb.memory.objects import memory_of

    objects, sightings = (int(x) for x in spec.split("x"))
    obs, schema = world(min(objects, 100), objects, sightings)
    fold_n = min(FOLD, len(obs) // 10)             # the last ones come in after the state is stored
    folder = root / spec
    t = time.perf_counter()
    with KnowledgeBase(schema=schema, path=folder) as kb:
        kb.observe(obs[:-fold_n])
    build = time.perf_counter() - t
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "linkkb", "train", "--reasoner", "persistence", "--kb", str(folder)],
                   capture_output=True, check=True)
    train = time.perf_counter() - t
    kb_args = ["--kb", str(folder)]
    row = {"size": spec, "objects": objects, "observations": len(obs) - fold_n, "folded_n": fold_n,
           "build_s": build, "train_s": train, "load_before": load(),
           "find_runs": [], "ask_runs": []}
    for _ in range(repeats):                        # side by side: floor, find, ask in turn
        row.setdefault("floor_runs", []).append(whole(["--version"], 1))
        whole(["find", "class=cup", *kb_args], 1, row["find_runs"])
        whole(["ask", "", "--target", "location", "--object", "0", *kb_args], 1, row["ask_runs"])
    for k in ("floor", "find", "ask"):
        row[f"{k}_s"] = statistics.median(row[f"{k}_runs"])
    kept_state = folder / state.STATE_DIR
    for path in [kept_state / summary.FILE, *kept_state.glob("answers-*.safetensors")]:
        path.unlink()
    row["find_rebuild_s"] = whole(["find", "class=cup", *kb_args], 1)    # summary and answers from the arrays
    (kept_state / state.ARRAYS_FILE).unlink()
    row["find_scan_s"] = whole(["find", "class=cup", *kb_args], 1)       # reads the store, stores the arrays
    with KnowledgeBase(path=folder) as kb:
        memory = memory_of(kb)
        t = time.perf_counter()
        kb.find("class=cup")
        row["first_find_in_process_ms"] = (time.perf_counter() - t) * 1000
        row["find_ms"] = median_ms(lambda: kb.find("class=cup"), 9)
        row["ask_ms"] = median_ms(lambda: kb.ask({}, "location", object="0"), 99)
        fold = memory.observed_more
        spent = []

        def timed(*a):
            t0 = time.perf_counter()
            fold(*a)
            spent.append(time.perf_counter() - t0)
        memory.observed_more = timed
        t = time.perf_counter()
        kb.observe(obs[-fold_n:])
        row["observe_s"] = time.perf_counter() - t
        row["fold_s"] = spent[0] if spent else None
        row["folded"] = memory.version == kb.data_version and len(memory.observed) == len(obs)
        kept_now = kept.load(folder, next(iter(memory.answers)), kb.schema) if memory.answers else None
        row["kept_current"] = (summary.load(folder, kb.data_version, kb.schema, len(memory.ids)) is not None
                               and kept_now is not None and bool((kept_now.digests == memory.digests).all()))
    row["load_after"] = load()
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="*", default=list(SIZES), help="OBJECTSxSIGHTINGS (default: %(default)s)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    compile_package()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for spec in args.sizes:
            rows.append(one_size(spec, Path(tmp), args.repeats))
            r = rows[-1]
            print(f"{r['size']:>9} {r['observations']:>7} obs: process find {r['find_s']:.2f} s, ask {r['ask_s']:.2f} s "
                  f"(python -m linkkb --version {r['floor_s']:.2f} s; find rebuilding the kept state {r['find_rebuild_s']:.2f} s, "
                  f"reading the store {r['find_scan_s']:.2f} s; load {r['load_before']} -> {r['load_after']}); "
                  f"in process find {r['find_ms']:.1f} ms, ask {r['ask_ms']:.2f} ms; fold {r['folded_n']} "
                  f"{r['fold_s']:.3f} s", flush=True)
            if args.json:                              # after each size: a long run keeps what it measured
                Path(args.json).write_text(json.dumps({"machine": os.environ.get("LINKKB_MACHINE", ""),
                                                       "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
