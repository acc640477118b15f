"""The open of a KB folder after ``kill -9`` of a write, beside a healthy open of the same folder.

A KB folder of ``--base`` observations of the household world's generator is imported with
``linkkb import``. Then, for each moment, ``linkkb import`` of ``--more`` further observations is
started and killed with SIGKILL that many seconds after it says "writing" (a moment past its end
lets it finish: the row of an open after a completed import). After each kill a fresh process opens
the folder read-only and counts its observations (``KnowledgeBase(path, read_only=True)``, ``len``),
then a writer does the same; each open is timed (wall s, peak RSS) and compared to the healthy
reader's open before any kill. Each row also says what the reader found: the observations before
the killed import, or before plus all of it.

    .venv/bin/python benchmarks/recovery.py --base 100000 --more 20000 --out docs/results/recovery
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from scale_import import machine, measure  # noqa: E402

OPEN = ("import sys\nfrom linkkb import KnowledgeBase\n"
        "kb = KnowledgeBase(path=sys.argv[1], read_only=sys.argv[2] == 'r')\nprint(len(kb))\nkb.close()\n")
LINKKB = [sys.executable, "-m", "linkkb.app.cli"]


def write(path: Path, n: int, seed: int, prefix: str) -> None:
    from linkkb.ontology.jsonl import observation_to_json
    from scale import stream_world

    with open(path, "w") as f:
        for o in stream_world(n, seed):
            d = observation_to_json(o)
            d["object_id"], d["instance_id"] = f"{prefix}{d['object_id']}", f"{prefix}{d['instance_id']}"
            f.write(json.dumps(d) + "\n")


def open_folder(folder: Path, mode: str) -> dict:
    m = measure([sys.executable, "-c", OPEN, str(folder), mode])
    m["observations"] = int(m.pop("stdout").strip())
    return m


def kill_import(folder: Path, data: Path, delay: float) -> int:
    """Start the import, SIGKILL it ``delay`` s after it says "writing"; its exit code."""
    p = subprocess.Popen(LINKKB + ["import", str(data), "--kb", str(folder)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    assert p.stderr is not None
    for line in p.stderr:
        if line.lstrip("\r").startswith("writing"):
            break
    deadline = time.monotonic() + delay
    while p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    if p.poll() is None:
        p.send_signal(signal.SIGKILL)
    p.wait()
    return p.returncode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", type=int, default=100_000)
    ap.add_argument("--more", type=int, default=20_000)
    ap.add_argument("--moments", default="1,5,15,1000", help="seconds after 'writing' (comma-separated)")
    ap.add_argument("--out", type=Path, default=None, help="write OUT.txt and OUT.json")
    args = ap.parse_args()
    from linkkb.ontology.text import table

    head = f"benchmarks/recovery.py: {machine()} (at start; a shared machine)"
    rows, results = [], []
    with tempfile.TemporaryDirectory(prefix="linkkb-recovery-") as tmp:
        tmp_path = Path(tmp)
        base, more, folder = tmp_path / "base.jsonl", tmp_path / "more.jsonl", tmp_path / "kb"
        write(base, args.base, 0, "b")
        write(more, args.more, 1, "m")
        subprocess.run(LINKKB + ["import", str(base), "--kb", str(folder)], check=True, capture_output=True)
        healthy = open_folder(folder, "r")
        results.append({"case": "healthy", "reader": healthy})
        rows.append(["healthy folder", "-", "reader", f"{healthy['s']:.2f}", f"{healthy['peak'] / 2**20:.0f}",
                     "1.00", f"{healthy['observations']:,}"])
        for moment in [float(x) for x in args.moments.split(",")]:
            rc = kill_import(folder, more, moment)
            case = f"kill -9 {moment:g} s after 'writing'" if rc == -signal.SIGKILL else "import finished"
            entry = {"case": case, "exit": rc}
            for mode, who in (("r", "reader"), ("w", "writer")):
                m = entry[who] = open_folder(folder, mode)
                found = ("before" if m["observations"] == args.base else
                         "before + all" if m["observations"] == args.base + args.more else "PARTIAL")
                rows.append([case, str(rc), who, f"{m['s']:.2f}", f"{m['peak'] / 2**20:.0f}",
                             f"{m['s'] / healthy['s']:.2f}", f"{m['observations']:,} ({found})"])
            results.append(entry)
            print(json.dumps(entry), file=sys.stderr, flush=True)
            if rc != -signal.SIGKILL:
                break
    text = "\n".join([head, f"KB folder of {args.base:,} observations; the killed import adds {args.more:,}", "",
                      table(rows, ["case", "exit", "next open", "wall s", "peak RSS MB", "/ healthy open",
                                   "observations found"])])
    print(text)
    if args.out is not None:
        args.out.with_suffix(".txt").write_text(text + "\n")
        args.out.with_suffix(".json").write_text(json.dumps({"machine": head, "results": results}, indent=1) + "\n")


if __name__ == "__main__":
    main()
