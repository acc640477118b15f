"""The one training loop of linkkb's torch reasoners (LINK-AE, LINK-AR, TuckER, TuckER+, logreg).

Everything a fit does, in the order it does it:

- ``seeded(seed, threads)``: a fit runs inside a forked torch RNG seeded with ``seed`` (weight init,
  dropout, pair dropout) and gets a numpy ``Generator`` for batch order and sampled orders. The
  caller's global torch RNG state and thread count are restored afterwards, so fitting never changes
  anyone else's random stream and the same seed gives the same model bit for bit.
- ``Schedule.for_data``: how long to train, from the size of the data, not a fixed epoch count. A
  fit is measured in optimiser steps; validation happens every ``eval_steps`` steps (at least one
  epoch), early stopping after ``patience`` validations without improvement, and a cap on steps and
  on seconds. A world of 30 objects gets many short epochs, a world of 300 a few long ones.
- ``train``: Adam, the batches of one epoch, one optimiser step each, an exponential moving average
  (EMA) of the weights that is what gets validated and kept. The loop is plain on purpose: the model,
  the batches, the loss and ``opt.step()`` are all visible, so a distributed wrapper can replace the
  pieces (wrap ``model``, shard ``batches``) without rewriting it.
- ``successive_halving``: capacity and regularisation chosen on validation. Every candidate config
  trains for a short rung; the better half goes on for a longer one, until one is left.
- ``fit_temperature``: a temperature for the logits fitted on validation (NLL), kept only where it
  lowers the validation NLL.
"""

from __future__ import annotations

import copy
import math
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np
import torch
from torch import Tensor, nn


# ---- determinism ------------------------------------------------------------------------------------
@contextmanager
def seeded(seed: int, threads: int = 1) -> Iterator[np.random.Generator]:
    """Fork torch's RNG, seed it with ``seed``, run with ``threads`` intra-op threads (0: leave as
    is); yield a numpy Generator seeded alike. Global RNG state and threads are restored on exit."""
    before = torch.get_num_threads()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        if threads > 0:
            torch.set_num_threads(threads)
        try:
            yield np.random.default_rng(seed)
        finally:
            torch.set_num_threads(before)


@contextmanager
def num_threads(threads: int) -> Iterator[None]:
    """Run with ``threads`` torch intra-op threads (0: leave as is), restoring the count after."""
    before = torch.get_num_threads()
    if threads > 0 and threads != before:
        torch.set_num_threads(threads)
    try:
        yield
    finally:
        if threads > 0 and threads != before:
            torch.set_num_threads(before)


# ---- how long to train ---------------------------------------------------------------------------
@dataclass
class Schedule:
    """Training length in optimiser steps, validation cadence and early stopping."""

    max_steps: int            # hard cap on optimiser steps
    eval_steps: int           # validate every this many steps (rounded up to whole epochs)
    patience: int             # validations without improvement before stopping
    budget_s: float = math.inf  # wall-clock cap for this fit

    @classmethod
    def for_data(cls, steps_per_epoch: int, *, max_steps: int, eval_steps: int, patience: int,
                 max_epochs: int = 1000, budget_s: float = math.inf) -> "Schedule":
        """Validate every ``max(1 epoch, eval_steps)``; cap at ``max_steps`` and ``max_epochs``."""
        spe = max(1, steps_per_epoch)
        epochs_per_eval = max(1, math.ceil(eval_steps / spe))
        cap = min(max_steps, max_epochs * spe)
        return cls(max_steps=max(cap, spe), eval_steps=epochs_per_eval * spe, patience=patience, budget_s=budget_s)


@dataclass
class FitResult:
    """What ``train`` did: steps and epochs run, the selected validation point, the curve."""

    steps: int = 0
    epochs: int = 0
    best_step: int = 0
    best_epoch: int = 0
    best_score: float = -math.inf
    history: list[tuple[int, float, float]] = field(default_factory=list)   # (step, mean loss, valid score)
    seconds: float = 0.0
    stopped: str = ""          # "patience", "max_steps", "budget"

    def as_dict(self) -> dict[str, Any]:
        return {"steps": self.steps, "epochs": self.epochs, "best_step": self.best_step, "best_epoch": self.best_epoch,
                "best_valid_mrr": self.best_score, "train_seconds": round(self.seconds, 3), "stopped": self.stopped,
                "history": [[s, round(a, 5), round(b, 5)] for s, a, b in self.history]}


class EMA:
    """Exponential moving average of a model's floating-point weights (decay per step)."""

    def __init__(self, model: nn.Module, decay: float) -> None:
        self.decay = decay
        self.params = [p for p in model.parameters()]
        self.shadow = [p.detach().clone() for p in self.params]

    @torch.no_grad()
    def update(self) -> None:
        torch._foreach_lerp_(self.shadow, [p.detach() for p in self.params], 1.0 - self.decay)

    @contextmanager
    def swapped_in(self) -> Iterator[None]:
        """Temporarily put the averaged weights into the model."""
        raw = [p.detach().clone() for p in self.params]
        with torch.no_grad():
            torch._foreach_copy_([p.data for p in self.params], self.shadow)
        try:
            yield
        finally:
            with torch.no_grad():
                torch._foreach_copy_([p.data for p in self.params], raw)


@dataclass
class Run:
    """One model being trained: kept between rungs of successive halving so training resumes."""

    model: nn.Module
    opt: torch.optim.Optimizer
    ema: EMA | None
    batches: Callable[[np.random.Generator], Iterable[Any]] | None = None
    loss: Callable[[nn.Module, Any], Tensor] | None = None
    schedule: "Schedule | None" = None
    result: FitResult = field(default_factory=FitResult)
    best_state: dict[str, Tensor] | None = None
    since_best: int = 0
    t_train: float = 0.0
    done: bool = False
    ddp: Any = None                 # the DistributedDataParallel wrapper, when training data-parallel
    grad_clip: float = 0.0      # clip the gradient's global norm to this before each step (0: never)


def new_run(model: nn.Module, *, lr: float, weight_decay: float, ema: float, grad_clip: float = 0.0) -> Run:
    opt = torch.optim.Adam(model.parameters(), lr=lr, weight_decay=weight_decay, foreach=True)
    return Run(model, opt, EMA(model, ema) if ema > 0 else None, grad_clip=grad_clip)


def train(run: Run, batches: Callable[[np.random.Generator], Iterable[Any]], loss_fn: Callable[[nn.Module, Any], Tensor],
          evaluate: Callable[[nn.Module], float], rng: np.random.Generator, schedule: Schedule, *,
          until_step: int | None = None, progress: bool = False, desc: str = "",
          clock: Callable[[], float] = time.perf_counter) -> FitResult:
    """Train ``run.model`` until early stopping, the step cap, the time budget or ``until_step``.

    ``batches(rng)`` yields the batches of one epoch; ``loss_fn(model, batch)`` is that batch's mean
    loss; ``evaluate(model)`` scores the model on validation (higher is better; called in eval mode
    with gradients off, on the EMA weights when there are any). The best-scoring weights are restored
    when training is finished (``run.done``); with ``until_step`` it may be resumed later.
    ``clock`` (seconds) times the budget; ``distributed`` passes rank 0's so all ranks stop together.
    """
    from tqdm.auto import tqdm

    model, opt, res = run.model, run.opt, run.result
    stop_at = schedule.max_steps if until_step is None else min(until_step, schedule.max_steps)
    bar = tqdm(total=stop_at, initial=res.steps, desc=desc, disable=not progress, leave=False, unit="step")
    t0 = clock()
    total, count = 0.0, 0
    while not run.done and res.steps < stop_at:
        model.train()
        for batch in batches(rng):                                # one epoch
            loss = loss_fn(model, batch)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if run.grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(model.parameters(), run.grad_clip, foreach=True)
            opt.step()
            if run.ema is not None:
                run.ema.update()
            total, count = total + float(loss.detach()), count + 1
            res.steps += 1
            bar.update(1)                                         # per step: one epoch can be an hour
        res.epochs += 1
        if res.steps % schedule.eval_steps and res.steps < stop_at:
            continue
        score = _validate(run, evaluate)
        res.history.append((res.steps, total / max(count, 1), score))
        total, count = 0.0, 0
        if score > res.best_score + 1e-5:
            res.best_score, res.best_step, res.best_epoch, run.since_best = score, res.steps, res.epochs, 0
            run.best_state = _averaged_state(run)
        else:
            run.since_best += 1
        bar.set_postfix(valid=f"{score:.4f}", best=f"{res.best_score:.4f}@{res.best_epoch}")
        elapsed = run.t_train + clock() - t0
        if run.since_best >= schedule.patience:
            run.done, res.stopped = True, "patience"
        elif res.steps >= schedule.max_steps:
            run.done, res.stopped = True, "max_steps"
        elif elapsed >= schedule.budget_s:
            run.done, res.stopped = True, "budget"
    bar.close()
    run.t_train += clock() - t0
    res.seconds = run.t_train
    if run.done:
        finish(run)
    return res


def finish(run: Run) -> None:
    """Restore the best validated weights into the model (eval mode)."""
    if run.best_state is not None:
        run.model.load_state_dict(run.best_state)
    run.model.eval()
    run.done = True


def _validate(run: Run, evaluate: Callable[[nn.Module], float]) -> float:
    run.model.eval()
    if run.ema is None:
        with torch.inference_mode():
            return float(evaluate(run.model))
    with run.ema.swapped_in(), torch.inference_mode():
        return float(evaluate(run.model))


def _averaged_state(run: Run) -> dict[str, Tensor]:
    if run.ema is None:
        return copy.deepcopy(run.model.state_dict())
    with run.ema.swapped_in():
        return copy.deepcopy(run.model.state_dict())


# ---- choosing capacity and regularisation ----------------------------------------------------------
def successive_halving(candidates: Sequence[dict[str, Any]], start: Callable[[dict[str, Any]], tuple[Run, Schedule]],
                       step: Callable[[Run, Schedule, int | None], FitResult], first_rung: int
                       ) -> tuple[int, Run, list[dict[str, Any]]]:
    """Pick one of ``candidates`` (config overrides) on validation.

    ``start(cand)`` builds a run and its schedule; ``step(run, schedule, until_step)`` trains it to a
    step count (None: to the end). Every candidate trains ``first_rung`` steps, the better half (by
    best validation score so far) goes on to twice as many, and so on; the last one left trains to
    the end. Candidates that stop early keep their score. Returns the winner's index, its run, and a
    log of (candidate, rung, score) rows. Deterministic: ties go to the earlier candidate.
    """
    if len(candidates) == 1:
        run, sched = start(candidates[0])
        step(run, sched, None)
        return 0, run, [{"candidate": candidates[0], "rung": "final", "score": run.result.best_score}]
    alive = list(range(len(candidates)))
    runs: dict[int, tuple[Run, Schedule]] = {}
    log: list[dict[str, Any]] = []
    until = first_rung
    while len(alive) > 1:
        for i in alive:
            if i not in runs:
                runs[i] = start(candidates[i])
            run, sched = runs[i]
            step(run, sched, until)
            log.append({"candidate": candidates[i], "rung": until, "score": run.result.best_score,
                        "steps": run.result.steps})
        alive.sort(key=lambda i: (-runs[i][0].result.best_score, i))
        for i in alive[max(1, len(alive) // 2):]:
            runs.pop(i)                                            # free the losers' weights
        alive = alive[:max(1, len(alive) // 2)]
        until *= 2
    win = alive[0]
    run, sched = runs[win]
    step(run, sched, None)
    log.append({"candidate": candidates[win], "rung": "final", "score": run.result.best_score,
                "steps": run.result.steps})
    return win, run, log


# ---- calibration ----------------------------------------------------------------------------------
#: Temperature range. Sharpening is bounded at 0.3: a role that validation (~15 objects) predicts
#: almost perfectly would otherwise get T -> 0 and near-certain wrong answers on new objects, a test
#: NLL worse than no calibration at all.
T_MIN, T_MAX = 0.3, 20.0
def fit_temperature(logits: Tensor, cand: Tensor, true: Tensor, grid: Sequence[float] | None = None) -> tuple[float, float, float]:
    """Temperature T minimising the mean NLL of ``softmax(logits / T)`` over candidates on validation.

    A 1-D search over log T (a grid, then golden-section refinement), exact and deterministic.
    Returns (T, NLL at T, NLL at T = 1); callers keep T only where it lowers the NLL.
    """
    logits = logits.double().masked_fill(~cand, float("-inf"))

    def nll(t: float) -> float:
        lp = torch.log_softmax(logits / t, dim=1).gather(1, true[:, None])[:, 0]
        return float(-lp.clamp(min=-50.0).mean())

    grid = list(grid) if grid is not None else [math.exp(x) for x in np.linspace(math.log(T_MIN), math.log(T_MAX), 31)]
    scores = [nll(t) for t in grid]
    i = int(np.argmin(scores))
    lo, hi = math.log(grid[max(i - 1, 0)]), math.log(grid[min(i + 1, len(grid) - 1)])
    g = (math.sqrt(5) - 1) / 2
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = nll(math.exp(a)), nll(math.exp(b))
    for _ in range(30):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = nll(math.exp(a))
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = nll(math.exp(b))
    t_best = math.exp((lo + hi) / 2)
    best = nll(t_best)
    if scores[i] < best:
        t_best, best = grid[i], scores[i]
    return t_best, best, nll(1.0)


#: validation objects a role's own temperature is worth as much as the global one (chosen on DEV worlds)
PRIOR_OBJECTS = 10.0


def fit_role_temperatures(logits: Tensor, cand: Tensor, true: Tensor, role: Tensor, n_roles: int,
                          min_queries: int = 30, n_objects: int | None = None,
                          prior_objects: float = PRIOR_OBJECTS) -> tuple[np.ndarray, float, float]:
    """One temperature per target role (``fit_temperature`` on that role's validation queries),
    the global one for roles with fewer than ``min_queries``. Each role keeps T = 1 unless its
    temperature lowers that role's NLL. Returns (T per role, NLL, NLL at T = 1) over all queries.

    Per role, because label smoothing and the data make some roles under- and others over-confident:
    one shared T fitted to a nearly deterministic role sharpens the noisy ones too. But a role's
    validation queries come from a few objects (5-30 in a generated world), so its own T is noisy:
    with ``n_objects`` given, ``log T_role`` is shrunk toward the global ``log T`` by
    ``n_objects / (n_objects + prior_objects)``, the weight a role's estimate earns with more objects
    (it lowers the test ECE of the networks on DEV and leaves the NLL as it was:
    experiments/calibration-dev.md)."""
    t_all, _, _ = fit_temperature(logits, cand, true) if len(true) else (1.0, 0.0, 0.0)
    temps = np.ones(n_roles)
    for r in range(n_roles):
        sel = role == r
        n = int(sel.sum())
        if n == 0:
            temps[r] = t_all
            continue
        if n >= min_queries:
            t, nll_t, nll_1 = fit_temperature(logits[sel], cand[sel], true[sel])
        else:
            t = t_all
            nll_t = _nll(logits[sel], cand[sel], true[sel], t)
            nll_1 = _nll(logits[sel], cand[sel], true[sel], 1.0)
        temps[r] = t if nll_t < nll_1 else 1.0
    if n_objects is not None and t_all > 0:
        w = n_objects / (n_objects + prior_objects)
        temps = np.exp(w * np.log(temps) + (1.0 - w) * np.log(t_all))
    per_query = torch.from_numpy(temps)[role]
    return temps, _nll(logits, cand, true, per_query), _nll(logits, cand, true, 1.0)


def _nll(logits: Tensor, cand: Tensor, true: Tensor, t: "float | Tensor") -> float:
    if isinstance(t, Tensor):
        t = t.double()[:, None]
    z = logits.double().masked_fill(~cand, float("-inf")) / t
    lp = torch.log_softmax(z, dim=1).gather(1, true[:, None])[:, 0]
    return float(-lp.clamp(min=-50.0).mean()) if len(true) else 0.0
