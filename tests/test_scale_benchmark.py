"""``benchmarks/scale.py --train-only``: the epoch benchmark runs end to end at a CI size, in one
process and data-parallel under torchrun, and an epoch is what its flags say (passes x rows / batch)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "scale.py"


def run(*flags: str) -> tuple[dict, str]:
    r = subprocess.run([sys.executable, str(SCRIPT), "--train-only", "--sizes", "1500", *flags],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    result = json.loads(next(line for line in r.stderr.splitlines() if line.startswith('{"n": 1500')))
    return result, r.stdout


@pytest.mark.parametrize("flags, passes, processes", [((), 1, None), (("--orders-per-epoch", "2", "--nproc", "2"), 2, 2)])
def test_one_epoch_is_the_passes_asked_for(flags, passes, processes):
    result, table = run(*flags)
    info = result["train_info"]
    assert info["epochs"] == 1 and info["steps"] == math.ceil(passes * info["train_rows"] / 128)
    assert result.get("processes") == processes
    assert info["train_rows"] + info["valid_rows"] == 1500
    assert f"{passes} order(s) per observation" in table and "1,500" in table


def test_the_import_benchmark_runs_linkkb_import_beside_raw_bulk_load(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--import", "--sizes", "300", "--out", str(tmp_path / "x")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    data = json.loads((tmp_path / "x.json").read_text())
    [result] = data["results"]
    cases = [k for k, v in result.items() if isinstance(v, dict)]
    assert cases == ["linkkb import --kb DIR (on disk)", "raw Store(path).bulk_load (on disk)",
                     "linkkb import (in memory)", "raw Store().bulk_load (in memory)"]
    assert all(result[c]["s"] > 0 and result[c]["cpu"] > 0 and result[c]["peak"] > 0 for c in cases)
    assert "cores" in data["machine"] and "cores" in r.stdout and (tmp_path / "x.txt").read_text().strip()
