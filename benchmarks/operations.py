"""What a robot team's operations see: how long ``linkkb stats --kb`` takes on a big KB folder, and how
fast Ctrl-C / SIGTERM act during a bulk import and an export.

For a KB folder of ``--observations`` observations of the household world (built once, untimed, in a
temporary folder, or ``--kb DIR`` given):

- ``stats``: ``linkkb stats --kb DIR`` as a user runs it (a fresh process each time: wall seconds,
  interpreter start included), and ``KnowledgeBase.stats()`` in one process (the counts alone);
- ``signals``: ``linkkb import FILE --kb NEW`` (the bulk load) and ``linkkb export OUT --kb DIR``, each
  sent SIGINT or SIGTERM ``--after`` seconds in (while still working), timed from the signal to the
  process's exit, with its exit code, and whether it left a partial output (the import's folder, the
  export's file).

Medians of ``--repeats``. Prints a table and writes ``--json`` (docs/results/operations.json).

    python benchmarks/operations.py [--observations 100000] [--repeats 3] [--after 3] [--kb DIR]
"""

from __future__ import annotations

import argparse
import json
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from run_record import run_fields, write_record

LINKKB = [sys.executable, "-m", "linkkb"]


def build(n: int, root: Path) -> tuple[Path, Path]:
    """The JSON Lines file of ``n`` observations and a KB folder holding them."""
    sys.path.insert(0, str(Path(__file__).parent))
    from scale import stream_world

    from linkkb.ontology import write_jsonl

    data, kb = root / f"obs{n}.jsonl", root / f"kb{n}"
    write_jsonl(data, stream_world(n))
    subprocess.run(LINKKB + ["import", str(data), "--kb", str(kb), "--quiet"], check=True)
    return data, kb


def stats_times(kb: Path, repeats: int) -> dict:
    cli = []
    for _ in range(repeats):
        t = time.perf_counter()
        subprocess.run(LINKKB + ["stats", "--kb", str(kb)], check=True, capture_output=True)
        cli.append(time.perf_counter() - t)
    probe = ("import time, json; from linkkb import KnowledgeBase\n"
             f"kb = KnowledgeBase.open({str(kb)!r}, read_only=True)\n"
             "t = time.perf_counter(); s = kb.stats(); dt = time.perf_counter() - t\n"
             "print(json.dumps({'seconds': dt, 'observations': s.observations}))")
    api = [json.loads(subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True,
                                     text=True).stdout.strip().splitlines()[-1]) for _ in range(repeats)]
    return {"cli_s": cli, "api_s": [a["seconds"] for a in api], "observations": api[0]["observations"]}


def signalled(cmd: list[str], signum: int, after: float, leftover: Path) -> dict:
    """Run ``cmd``, send ``signum`` after ``after`` s, time until it exits."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, preexec_fn=_default_signals)
    time.sleep(after)
    finished_before = proc.poll() is not None
    t = time.perf_counter()
    proc.send_signal(signum)
    _, stderr = proc.communicate(timeout=600)
    return {"seconds": time.perf_counter() - t, "code": proc.returncode, "finished_before": finished_before,
            "left_output": leftover.exists(), "stderr": stderr.decode(errors="replace").strip()[-200:]}


def _default_signals() -> None:
    """In the child: SIGINT as a terminal delivers it (a shell's background job inherits it ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def signal_times(data: Path, kb: Path, root: Path, repeats: int, after: float) -> list[dict]:
    rows = []
    for what in ("import", "export"):
        for signum in (signal.SIGINT, signal.SIGTERM):
            runs = []
            for i in range(repeats):
                out = root / f"{what}-{signum}-{i}"
                cmd = (LINKKB + ["import", str(data), "--kb", str(out), "--quiet"] if what == "import"
                       else LINKKB + ["export", str(out) + ".nq", "--kb", str(kb), "--quiet"])
                runs.append(signalled(cmd, signum, after, out if what == "import" else Path(str(out) + ".nq")))
            rows.append({"command": f"linkkb {what}", "signal": signal.Signals(signum).name, "runs": runs,
                         "median_s": statistics.median(r["seconds"] for r in runs)})
    return rows


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--observations", type=int, default=100_000)
    p.add_argument("--kb", default=None, help="an existing KB folder (and --data its JSON Lines) instead of building")
    p.add_argument("--data", default=None)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--after", type=float, default=3.0, help="seconds into the work the signal is sent")
    p.add_argument("--json", default="docs/results/operations.json")
    args = p.parse_args()
    from linkkb.ontology.text import table

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        data, kb = (Path(args.data), Path(args.kb)) if args.kb else build(args.observations, root)
        st = stats_times(kb, args.repeats)
        sig = signal_times(data, kb, root, args.repeats, args.after)
    print(table([["linkkb stats --kb DIR (whole process)", f"{statistics.median(st['cli_s']):.2f}"],
                 ["KnowledgeBase.stats() (in process)", f"{statistics.median(st['api_s']):.3f}"]],
                [f"stats, {st['observations']:,} observations", "median s"]))
    print()
    print(table([[r["command"], r["signal"], f"{r['median_s']:.2f}", ",".join(str(x["code"]) for x in r["runs"]),
                  sum(x["left_output"] for x in r["runs"]), sum(x["finished_before"] for x in r["runs"])] for r in sig],
                ["command", "signal", f"s to exit (median of {args.repeats})", "exit codes", "left output",
                 "done before the signal"]))
    write_record(args.json, {"benchmark": "operations", **run_fields(), "after_s": args.after,
                             "repeats": args.repeats, "stats": st, "signals": sig})
    return 0


if __name__ == "__main__":
    sys.exit(main())
