"""Whole-process latency of ``linkkb ask --kb DIR`` with a stored model (what a robot's script pays
for one question), and which heavy modules each process imported.

Setup (not timed): the built-in household world is imported into a fresh KB folder and each
reasoner is trained once with ``linkkb train --kb``. Then every command is run ``--runs`` times as
a fresh process and the median wall time is reported, side by side in one run:

- ``python -c pass``: the interpreter alone (the floor), and ``import torch`` (the floor of any
  torch reasoner);
- ``ask --kb DIR --reasoner R``: the stored model, no training (a torch reasoner answers in numpy,
  ``reasoners/numpy_forward.py``), and for the torch reasoners the same with
  ``LINKKB_TORCH_ANSWERS=1`` (the stored model answered by torch instead of the numpy path);
- ``ask --reasoner R`` (no ``--kb``): the old way, loading the world and training again each time.

Targets: cooccur <= 0.6 s, link-ar <= 1.5 s for ``ask --kb``.

    python benchmarks/cli_latency.py [--runs 5] [--reasoners cooccur,link-ar] [--keep DIR]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGETS = {"cooccur": 0.6, "link-ar": 1.5}
QUERY = ["class=cup material=glass", "--target", "location"]

# runs the CLI in this process and reports afterwards which heavy modules it imported
PROBE = ("import sys; from linkkb.app.cli import main; code = main(sys.argv[1:]); "
         "print('MODULES', ' '.join(m for m in ('torch', 'rdflib', 'rdflib.plugins.sparql', 'fastapi', 'matplotlib') "
         "if m in sys.modules), file=sys.stderr); sys.exit(code)")
TORCH_REASONERS = ("link-ae", "link-ar", "logreg", "tucker", "tucker-plus")


def timed(cmd: list[str], runs: int, env: dict[str, str] | None = None) -> tuple[float, str]:
    times, modules = [], ""
    for _ in range(runs):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **(env or {})})
        times.append(time.perf_counter() - t0)
        if out.returncode != 0:
            raise SystemExit(f"failed: {' '.join(cmd)}\n{out.stderr}")
        modules = next((ln[len("MODULES"):].strip() for ln in out.stderr.splitlines() if ln.startswith("MODULES")),
                       modules)
    return statistics.median(times), modules or "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--reasoners", default="cooccur,link-ar")
    ap.add_argument("--keep", default=None, metavar="DIR", help="use (and keep) this KB folder")
    ap.add_argument("--no-retrain-baseline", action="store_true",
                    help="skip the old 'ask without --kb' rows (they train each time: slow for link-ar)")
    args = ap.parse_args()
    reasoners = [r.strip() for r in args.reasoners.split(",") if r.strip()]
    py = sys.executable
    linkkb = [py, "-c", PROBE]
    tmp = None
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="linkkb-bench-")) / "kb"
    tmp = None if args.keep else folder.parent
    try:
        if not (folder / "kb.json").exists():
            household = Path(__file__).resolve().parents[1] / "ontology" / "data" / "household.jsonl"
            subprocess.run([py, "-m", "linkkb.app.cli", "import", str(household), "--kb", str(folder)], check=True,
                           capture_output=True)
        for r in reasoners:
            if not (folder / "models" / r / "trained_on.json").exists():
                print(f"setup: training {r} into {folder} ...", file=sys.stderr)
                subprocess.run([py, "-m", "linkkb.app.cli", "train", "--kb", str(folder), "--reasoner", r,
                                "--no-progress"], check=True, capture_output=True)
        rows = []
        floor, _ = timed([py, "-c", "pass"], args.runs)
        rows.append(("python -c pass", "", floor, "-", ""))
        if any(r in TORCH_REASONERS for r in reasoners):    # what a torch reasoner paid before the numpy path
            t, _ = timed([py, "-c", "import torch"], args.runs)
            rows.append(("python -c 'import torch'", "", t, "torch", ""))
        for r in reasoners:
            t, mods = timed(linkkb + ["ask", *QUERY, "--kb", str(folder), "--reasoner", r], args.runs)
            target = TARGETS.get(r)
            verdict = "" if target is None else (f"<= {target} s: " + ("yes" if t <= target else "NO"))
            rows.append((f"ask --kb DIR --reasoner {r}", "stored model", t, mods, verdict))
            if r in TORCH_REASONERS:
                t, mods = timed(linkkb + ["ask", *QUERY, "--kb", str(folder), "--reasoner", r], args.runs,
                                {"LINKKB_TORCH_ANSWERS": "1"})
                rows.append(("  same, LINKKB_TORCH_ANSWERS=1", "stored model, torch", t, mods, ""))
        if not args.no_retrain_baseline:
            for r in reasoners:
                t, mods = timed(linkkb + ["ask", *QUERY, "--reasoner", r], args.runs)
                rows.append((f"ask --reasoner {r} (no --kb)", "loads the world, trains", t, mods, ""))
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    w = max(len(r[0]) for r in rows)
    print(f"whole-process wall time, median of {args.runs} runs ({sys.platform}, python {sys.version.split()[0]})")
    print(f"{'command':<{w}}  {'model':<24}  {'median s':>8}  {'heavy imports':<22}  target")
    print(f"{'-' * w}  {'-' * 24}  {'-' * 8}  {'-' * 22}  ------")
    for cmd, model, t, mods, verdict in rows:
        print(f"{cmd:<{w}}  {model:<24}  {t:8.3f}  {mods:<22}  {verdict}")


if __name__ == "__main__":
    main()
