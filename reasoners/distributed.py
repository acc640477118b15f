"""Data-parallel training of the torch reasoners with ``torch.distributed`` (DistributedDataParallel).

Launch W processes with torchrun; each runs the same fit on its own shard of the training data:

    torchrun --nproc_per_node=2 -m linkkb train --reasoner link-ar --kb DIR --distributed

What each process does, and why the result is the one-process model up to seed noise:

- ``init_from_env``: join the process group torchrun describes (``RANK``, ``WORLD_SIZE``,
  ``MASTER_ADDR``, ``MASTER_PORT``) with the gloo backend: linkkb's reasoners train on the CPU
  (NCCL only reduces CUDA tensors).
- ``shard``: a seeded permutation of the training rows dealt round-robin, so the shards are
  disjoint, cover the data and differ in size by at most one row. Validation data is not sharded.
- ``fit``: the reasoner's own ``fit`` (search, training, calibration) on the shard, with two
  changes. The batch size is split: each process takes ``batch_size / W`` rows, so one step of W
  processes sees the configured global batch and the schedule (steps, validation cadence, early
  stopping) means what it means for one process. And the loop is ``DistributedLoop``.
- ``DistributedLoop`` is ``training.train`` with its pieces replaced, not a second loop:
  - the model and loss go inside one module wrapped in DDP, whose forward is the loss, so DDP
    averages the gradients of every step over the processes (all ranks then take the same Adam
    step and keep the same weights and EMA: the test checks they are identical bit for bit);
  - an epoch is rank 0's epoch: before each step rank 0 says whether it has another batch, and
    a rank whose shard ran out starts it again (shards differ by one row, so by one batch);
  - validation runs on rank 0 alone and its score is broadcast, so early stopping, the choice
    of config (successive halving) and the time budget (rank 0's clock) are decided once, on rank
    0, and all ranks stop together;
  - only rank 0 shows a progress bar.
- After the fit, rank 0's temperatures are broadcast, and ``fit_info["distributed"]`` records the
  world size, each rank's shard size and a SHA-256 of each rank's final weights.

Only rank 0 saves the model (``linkkb train`` sees to that); the saved folder is the usual one
(safetensors + JSON) and loads without torch.distributed. Like every reasoner module, this one
never touches RDF: it gets a ``Dataset`` and gives back a fitted reasoner.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import os
import time
from dataclasses import dataclass
from datetime import timedelta
from typing import Any, Callable, Iterable, Iterator

import numpy as np
import torch
import torch.distributed as dist
from torch import Tensor, nn
from torch.nn.parallel import DistributedDataParallel

from linkkb.ontology import Dataset, ReasonerError

from . import training
from .experts import experts_info, fit_experts
from .metrics import missing_one
from .wrappers import TorchReasoner
from .torch_util import split_off_valid
from .training import FitResult, Run, Schedule

#: The environment torchrun sets for every process it starts.
TORCHRUN_ENV = ("RANK", "WORLD_SIZE", "MASTER_ADDR", "MASTER_PORT")
#: Reasoners whose training is per example, so a shard's examples are a sample of the whole: they
#: train data-parallel. TuckER and TuckER+ also count over the training data (a prior, a fitted
#: combination); on a shard each rank would count only its part, so they are refused.
DATA_PARALLEL = ("link-ae", "link-ar", "logreg")
#: Salt of the shard permutation (so it is not the permutation of the object split with the same seed).
SHARD_SALT = 104_729


@dataclass(frozen=True)
class Context:
    """This process's place in the process group."""

    rank: int
    world_size: int
    backend: str

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def launched_by_torchrun() -> bool:
    """Whether the environment torchrun (or another launcher) sets for a process group is there."""
    return all(os.environ.get(k) for k in TORCHRUN_ENV)


def init_from_env(backend: str = "gloo", timeout_s: float = 600.0) -> Context:
    """Join the process group described by torchrun's environment; a clear error when there is none."""
    if not dist.is_initialized():
        missing = [k for k in TORCHRUN_ENV if not os.environ.get(k)]
        if missing:
            raise ReasonerError(f"--distributed needs the processes torchrun starts ({', '.join(missing)} not set): "
                                "run `torchrun --nproc_per_node=2 -m linkkb train ... --distributed`, "
                                "or leave out --distributed to train in this one process")
        dist.init_process_group(backend, timeout=timedelta(seconds=timeout_s))
    return current()  # type: ignore[return-value]


def current() -> Context | None:
    """This process's context, or None when no process group is set up."""
    if not (dist.is_available() and dist.is_initialized()):
        return None
    return Context(dist.get_rank(), dist.get_world_size(), str(dist.get_backend()))


def shutdown(wait: bool = True) -> None:
    """Leave the process group; ``wait``: after a barrier, so no rank leaves while another needs it."""
    if dist.is_available() and dist.is_initialized():
        if wait:
            dist.barrier()
        dist.destroy_process_group()


# ---- the data ---------------------------------------------------------------------------------------
def shard_index(n: int, rank: int, world_size: int, seed: int) -> np.ndarray:
    """Row indices of ``rank``'s shard of ``n`` rows: a seeded permutation dealt round-robin (sorted)."""
    order = np.random.default_rng(seed + SHARD_SALT).permutation(n)
    return np.sort(order[rank::world_size])


def shard(data: Dataset, rank: int, world_size: int, seed: int) -> Dataset:
    """``rank``'s shard of ``data``: disjoint from the others', together they cover it."""
    return data.subset(shard_index(len(data), rank, world_size, seed), data.part)


# ---- the loop ----------------------------------------------------------------------------------------
class _LossOf(nn.Module):
    """A network and its loss as one module: DDP's forward is then the loss, so its gradient hooks
    see every parameter the loss used, however the loss calls the network."""

    def __init__(self, net: nn.Module, loss_fn: Callable[[nn.Module, Any], Tensor]) -> None:
        super().__init__()
        self.net, self.loss_fn = net, loss_fn

    def forward(self, batch: Any) -> Tensor:
        return self.loss_fn(self.net, batch)


class DistributedLoop:
    """``training.train`` across the process group (a drop-in ``TorchReasoner.train_loop``)."""

    def __init__(self, ctx: Context) -> None:
        self.ctx = ctx

    def __call__(self, run: Run, batches: Callable[[np.random.Generator], Iterable[Any]],
                 loss_fn: Callable[[nn.Module, Any], Tensor], evaluate: Callable[[nn.Module], float],
                 rng: np.random.Generator, schedule: Schedule, *, until_step: int | None = None,
                 progress: bool = False, desc: str = "") -> FitResult:
        ddp = self._wrapped(run, loss_fn)
        return training.train(run, self._rank0_epochs(batches), lambda _net, batch: ddp(batch),
                              self._rank0_score(evaluate), rng, self._broadcast(schedule),
                              until_step=until_step, progress=progress and self.ctx.is_main, desc=desc,
                              clock=self._rank0_clock)

    def _wrapped(self, run: Run, loss_fn: Callable[[nn.Module, Any], Tensor]) -> DistributedDataParallel:
        """The run's DDP module, made once per run (successive halving resumes runs)."""
        ddp = run.ddp
        if ddp is None:
            # DDP broadcasts rank 0's weights to all ranks here; the EMA must start from them too
            ddp = DistributedDataParallel(_LossOf(run.model, loss_fn), **_NO_BUFFER_SYNC)
            if run.ema is not None and run.result.steps == 0:
                run.ema.shadow = [p.detach().clone() for p in run.ema.params]
            run.ddp = ddp
        return ddp

    def _rank0_epochs(self, batches: Callable[[np.random.Generator], Iterable[Any]]
                      ) -> Callable[[np.random.Generator], Iterator[Any]]:
        """An epoch is rank 0's: each step, rank 0 says whether it has a batch; another rank whose
        shard ran out starts its shard again. Every rank thus takes the same number of steps."""
        def epoch(rng: np.random.Generator) -> Iterator[Any]:
            it = iter(batches(rng))
            while True:
                batch = next(it, _END)
                if batch is _END and not self.ctx.is_main:
                    it = iter(batches(rng))
                    batch = next(it, _END)
                    if batch is _END:
                        raise ReasonerError(f"rank {self.ctx.rank} has no training batches: its shard is empty")
                go = torch.tensor([batch is not _END], dtype=torch.int32)
                dist.broadcast(go, src=0)
                if not bool(go):
                    return
                yield batch
        return epoch

    def _rank0_score(self, evaluate: Callable[[nn.Module], float]) -> Callable[[nn.Module], float]:
        """Validation on rank 0 only; every rank gets its score (so all decide the same)."""
        def score(net: nn.Module) -> float:
            value = torch.tensor([float(evaluate(net)) if self.ctx.is_main else 0.0], dtype=torch.float64)
            dist.broadcast(value, src=0)
            return float(value)
        return score

    def _rank0_clock(self) -> float:
        now = torch.tensor([time.perf_counter()], dtype=torch.float64)
        dist.broadcast(now, src=0)
        return float(now)

    def _broadcast(self, obj: Any) -> Any:
        box = [obj]
        dist.broadcast_object_list(box, src=0)
        return box[0]


_END = object()
#: The buffers (value -> role tables) are the same on every rank and never change: no sync per step
#: (the keyword was renamed in torch 2.13; torch>=2.2 is supported).
_NO_BUFFER_SYNC = ({"forward_sync_buffers": False}
                   if "forward_sync_buffers" in inspect.signature(DistributedDataParallel).parameters
                   else {"broadcast_buffers": False})


# ---- one fit over the process group ---------------------------------------------------------------
def rank_seed(seed: int, rank: int) -> int:
    """The seed of rank's fit: rank 0 keeps ``seed`` (so its initial weights, which DDP hands to
    every rank, are the one-process model's); other ranks get their own dropout and order noise."""
    return seed + 1_000_003 * rank


def fit(reasoner: TorchReasoner, train: Dataset, valid: Dataset | None = None, seed: int = 0,
        progress: bool = False, ctx: Context | None = None) -> TorchReasoner:
    """Fit ``reasoner`` data-parallel over the process group, each rank on its shard of ``train``.

    Every rank calls this with the same arguments (the whole ``train``; it keeps its shard). All
    ranks end with the same fitted reasoner; the caller saves it on rank 0 only."""
    ctx = ctx or current()
    if ctx is None:
        raise ReasonerError("distributed.fit needs a process group: call init_from_env() first (under torchrun)")
    if not isinstance(reasoner, TorchReasoner) or reasoner.name not in DATA_PARALLEL:
        raise ReasonerError(f"{reasoner.name!r} cannot train distributed: --distributed trains "
                            f"{', '.join(DATA_PARALLEL)}")
    if valid is None or len(valid) == 0:
        train, valid = split_off_valid(train, seed)         # the same split on every rank, before sharding
    part = shard(train, ctx.rank, ctx.world_size, seed)
    counts = [None] * ctx.world_size
    dist.all_gather_object(counts, len(part))
    if min(counts) == 0:                                    # type: ignore[type-var]
        raise ReasonerError(f"{len(train)} training observations are too few for {ctx.world_size} processes")

    config = reasoner.config
    per_rank = {int(b): max(1, math.ceil(int(b) / ctx.world_size))
                for b in [config["batch_size"], *config["search"].get("batch_size", [])]}
    # the experts (seconds) are fitted after the network, on the whole training data
    reasoner.config = {**config, "batch_size": per_rank[int(config["batch_size"])], "expert": False}
    if "batch_size" in config["search"]:
        reasoner.config["search"] = {**config["search"],
                                     "batch_size": [per_rank[int(b)] for b in config["search"]["batch_size"]]}
    reasoner.train_loop = DistributedLoop(ctx)
    try:
        reasoner.fit(part, valid, seed=rank_seed(seed, ctx.rank), progress=progress and ctx.is_main)
    finally:
        reasoner.train_loop = training.train
        chosen = reasoner.config["batch_size"]
        reasoner.config = {**reasoner.config, "search": config["search"], "expert": config["expert"],
                           "batch_size": next((g for g, r in per_rank.items() if r == chosen), config["batch_size"])}

    temperature = torch.from_numpy(np.ascontiguousarray(reasoner.temperature, dtype=np.float64))
    dist.broadcast(temperature, src=0)                      # calibration as decided on rank 0
    reasoner.temperature = temperature.numpy()
    if config["expert"]:                                    # deterministic: the same on every rank
        queries, true, _ = missing_one(valid)
        reasoner.experts, log = fit_experts(config["expert"], reasoner.schema, train, valid, queries, true,
                                            reasoner.predict(queries), seed)
        reasoner.fit_info.update({"experts": experts_info(reasoner.experts), "expert_search": log})
    digests = [None] * ctx.world_size
    dist.all_gather_object(digests, weights_digest(reasoner.net))
    reasoner.fit_info.update({
        "seed": seed, "train_rows": len(train),
        "distributed": {"world_size": ctx.world_size, "backend": ctx.backend, "shard_rows": counts,
                        "batch_size_per_process": per_rank[int(reasoner.config["batch_size"])],
                        "weights_sha256": digests, "weights_identical": len(set(digests)) == 1}})
    return reasoner


def weights_digest(net: nn.Module | None) -> str:
    """SHA-256 over a network's state (names, shapes and bytes), to compare ranks' weights."""
    h = hashlib.sha256()
    for name, t in sorted((net.state_dict() if net is not None else {}).items()):
        h.update(name.encode())
        h.update(str(tuple(t.shape)).encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()
