"""Data-parallel training (``reasoners/distributed.py``) with two real processes on loopback (gloo).

- ``test_two_processes_match_one_process``: two processes started with ``torch.multiprocessing``
  train link-ar on a small world; each records the observations its reasoner was handed and its
  final weights. The shards must be disjoint and cover the training split, the weights identical
  bit for bit on both ranks, and the held-out MRR within a stated tolerance of one process's.
- ``test_torchrun_cli_trains_from_a_kb_folder``: ``torchrun --nproc_per_node=2 -m linkkb train
  --kb DIR --distributed`` end to end: both processes read the KB folder, rank 0 alone reports
  and writes the model, which loads like any other.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch.multiprocessing as mp

from linkkb.app.cli import main
from linkkb.ontology import ReasonerError, write_jsonl
from linkkb.reasoners import distributed
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.metrics import missing_one, quick_mrr
from linkkb.reasoners.registry import create
from loglin import loglin_schema, loglin_world

SCHEMA = loglin_schema(4)  # tests/loglin.py: class decides material; dampness and class shift the room

TRAIN, VALID, TEST = (loglin_world(SCHEMA, n, seed) for n, seed in ((100, 0), (25, 1), (40, 2)))
CONFIG = {"d_model": 32, "n_heads": 2, "d_ff": 32, "max_steps": 200}
#: |MRR(2 processes) - MRR(1 process)| allowed on TEST. Seed noise measured on this world and
#: config (seeds 0-3): one process 0.883-0.893, two processes 0.874-0.897 (seed 0: 0.893 and 0.897).
TOLERANCE = 0.03


def test_mrr(model) -> float:
    queries, true, _ = missing_one(TEST)
    return float(quick_mrr(model.predict(queries), SCHEMA, queries, true))


test_mrr.__test__ = False   # a helper, not a test


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _worker(rank: int, world_size: int, port: int, out: str) -> None:
    """One rank: join the group on loopback, fit, write what it trained on and its weights."""
    from safetensors.numpy import save_file

    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), RANK=str(rank), WORLD_SIZE=str(world_size))
    ctx = distributed.init_from_env()
    model = create("link-ar", SCHEMA, **CONFIG)
    seen: list[str] = []

    class Seen(model.network):                  # the network, noting what it trains on
        def prepare(self, data):
            seen.extend(data.instance_ids.tolist())
            super().prepare(data)

    model.network = Seen
    distributed.fit(model, TRAIN, VALID, seed=0, ctx=ctx)
    save_file(model.state(), f"{out}/rank{rank}.safetensors")
    Path(f"{out}/rank{rank}.json").write_text(json.dumps({"seen": seen, "mrr": test_mrr(model),
                                                         "info": model.fit_info["distributed"]}))
    distributed.shutdown()


def test_two_processes_match_one_process(tmp_path):
    from safetensors.numpy import load_file

    mp.spawn(_worker, args=(2, free_port(), str(tmp_path)), nprocs=2, join=True)
    ranks = [json.loads((tmp_path / f"rank{r}.json").read_text()) for r in range(2)]

    # (a) the shards are disjoint and together are the training split (no row twice, none left out)
    shards = [r["seen"] for r in ranks]
    assert all(len(s) == len(set(s)) > 0 for s in shards)
    assert not set(shards[0]) & set(shards[1])
    assert sorted(shards[0] + shards[1]) == sorted(TRAIN.instance_ids.tolist())
    assert ranks[0]["info"]["shard_rows"] == [len(s) for s in shards]

    # (b) the same weights on both ranks, bit for bit
    w0, w1 = (load_file(str(tmp_path / f"rank{r}.safetensors")) for r in range(2))
    assert sorted(w0) == sorted(w1)
    assert all(np.array_equal(w0[k], w1[k]) for k in w0)
    assert ranks[0]["info"]["weights_identical"] and ranks[0]["mrr"] == ranks[1]["mrr"]

    # (c) the accuracy of one process, within seed noise; and clearly learned (prior: ranks by frequency)
    one = create("link-ar", SCHEMA, **CONFIG).fit(TRAIN, VALID, seed=0)
    prior = create("prior", SCHEMA).fit(TRAIN, VALID, seed=0)
    assert abs(ranks[0]["mrr"] - test_mrr(one)) <= TOLERANCE, (ranks[0]["mrr"], test_mrr(one))
    assert ranks[0]["mrr"] > test_mrr(prior) + 0.05, (ranks[0]["mrr"], test_mrr(prior))


def test_shards_are_disjoint_cover_and_balance():
    for n, world in [(0, 2), (1, 2), (7, 3), (1000, 2), (1001, 4)]:
        parts = [distributed.shard_index(n, r, world, seed=3) for r in range(world)]
        assert sorted(np.concatenate(parts).tolist()) == list(range(n))
        assert max(map(len, parts)) - min(map(len, parts)) <= 1
    assert not np.array_equal(distributed.shard_index(100, 0, 2, 0), distributed.shard_index(100, 0, 2, 1))


def test_distributed_without_torchrun_is_a_clear_error(tmp_path, monkeypatch, capsys):
    for key in distributed.TORCHRUN_ENV:
        monkeypatch.delenv(key, raising=False)
    assert main(["train", "--out", str(tmp_path / "m"), "--distributed"]) == 2
    err = capsys.readouterr().err
    assert "torchrun --nproc_per_node" in err and "RANK" in err
    assert not (tmp_path / "m").exists()


def test_torchrun_cli_trains_from_a_kb_folder(tmp_path):
    from linkkb.io.sources import builtin_observations

    observations = builtin_observations()
    objects = sorted({o.object_id for o in observations})[:60]
    write_jsonl(tmp_path / "some.jsonl", [o for o in observations if o.object_id in set(objects)])
    kb = tmp_path / "kb"
    assert main(["import", str(tmp_path / "some.jsonl"), "--kb", str(kb)]) == 0
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--master_addr=127.0.0.1",
           f"--master_port={free_port()}", "-m", "linkkb", "train", "--reasoner", "link-ae", "--kb", str(kb),
           "--distributed", "--no-progress", "--set", "d_model=16", "n_heads=2", "d_ff=16", "max_steps=20"]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=240)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.count("trained link-ae") == 1             # rank 0 alone reports
    assert "2 processes (gloo)" in done.stdout and "identical on every rank: yes" in done.stdout
    folder = kb / "models" / "link-ae"
    trained_on = json.loads((folder / "trained_on.json").read_text())
    d = trained_on["info"]["distributed"]
    assert d["world_size"] == 2 and d["weights_identical"] and len(set(d["weights_sha256"])) == 1
    assert sum(d["shard_rows"]) == trained_on["info"]["train"]
    assert load_model(folder).fitted                              # an ordinary model folder


def test_a_reasoner_outside_the_shared_loop_is_refused():
    class NoGroup:                                    # refused before any collective is needed
        rank, world_size, backend, is_main = 0, 1, "gloo", True

    for name, cfg in [("cooccur", {}), ("tucker-plus", {"d_e": 8, "d_r": 4})]:
        with pytest.raises(ReasonerError, match="cannot train distributed: --distributed trains link-ae"):
            distributed.fit(create(name, SCHEMA, **cfg), TRAIN, VALID, ctx=NoGroup())  # type: ignore[arg-type]
