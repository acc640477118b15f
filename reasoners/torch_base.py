"""The plain network every torch reasoner is built on, and the loop that trains it.

A torch network maps a query (a set of known value ids and a target role) to one logit per value id.
``TorchNetwork`` holds the training alone:

    fit       seeded(seed) -> choose a config by successive halving on validation MRR
              (training.successive_halving over ``config["search"]``) -> train the winner to its
              early-stopping point -> ``after_fit`` (a second stage: TuckER+ fits its combination)
    predict   softmax of the logits over the target role's values that are not already known
    save      the network's weights (``net.<name>``)

Calibration, ensembles and expert mixtures are not here: they are wrappers composed around networks
(:mod:`linkkb.reasoners.wrappers`), and a registered torch reasoner (``link-ae`` ...) is such a
composition, ``Mixture(Calibrated(Ensemble(networks)))`` as its config says.

A subclass says only what is its own (see ``LinkAENetwork`` for the shortest complete example):

    build(cfg) -> nn.Module                        the network for one config
    prepare(train)                                 (optional) precompute training examples / counts
    batches(cfg) -> (batches(rng), loss(net, b), steps_per_epoch)
    query_logits(net, known (B, V) bool, target (B,)) -> (B, V) logits

Search: ``config["search"]`` maps config keys to lists of values; the grid of their combinations is
the candidate set (``{}``: the config as given). The chosen values are written into ``config``, so a
saved model rebuilds the chosen network.
"""

from __future__ import annotations

import itertools
import math
import time
from typing import Any, Callable, Iterable

import numpy as np
import torch
from torch import Tensor, nn

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema

from .base import Reasoner
from .torch_util import known_mask, load_module_state, missing_one_eval, module_state, split_off_valid
from . import numpy_ops, training
from .training import FitResult, Run, Schedule, new_run, num_threads, seeded, successive_halving

Batches = Callable[[np.random.Generator], Iterable[Any]]
LossFn = Callable[[nn.Module, Any], Tensor]


class TorchNetwork(Reasoner):
    """One network: one fit (search, train), raw answering logits, one save format (``net.*``)."""

    def __init__(self, schema: Schema, name: str = "", **config: Any) -> None:
        if name:                              # the registered reasoner's name, for messages and progress
            self.name = name
        super().__init__(schema, **config)
        bad = set(self.config["search"]) - set(self.default_config()) - {"search"}
        if bad:
            raise ModelError(f"{self.name}: search over unknown config keys {sorted(bad)}")
        self._role_values = torch.from_numpy(schema.value_role[None, :] == np.arange(schema.n_roles)[:, None])
        self.net: nn.Module | None = None     # built by fit or load_state (building draws random weights)
        self.fitted = False
        # the loop ``fit`` trains with (``training.train``'s signature); ``distributed.fit`` swaps in a DDP one
        self.train_loop: Callable[..., FitResult] = training.train

    # ---- what a subclass provides ---------------------------------------------------------------------
    def build(self, cfg: dict[str, Any]) -> nn.Module:
        raise NotImplementedError

    def prepare(self, train: Dataset) -> None:
        """Precompute what ``batches`` needs from the training data (called once per fit)."""

    def batches(self, cfg: dict[str, Any]) -> tuple[Batches, LossFn, int]:
        raise NotImplementedError

    def query_logits(self, net: nn.Module, known: Tensor, target: Tensor) -> Tensor:
        raise NotImplementedError

    def after_fit(self, train: Dataset, valid: Dataset, ev: Any, rng: np.random.Generator) -> None:
        """Hook for a second stage after the network is chosen (TuckER+ fits its combination)."""

    # ---- fitting ------------------------------------------------------------------------------------------
    def candidates(self) -> list[dict[str, Any]]:
        """The grid of ``config["search"]``: one dict of overrides per combination, in grid order."""
        grid = self.config["search"]
        keys = list(grid)
        return [dict(zip(keys, vals)) for vals in itertools.product(*(grid[k] for k in keys))] or [{}]

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False,
            reseed: tuple[int, list[int], str] | None = None):
        """Search ``config["search"]`` and train the winner. With ``reseed`` = (torch seed, batch-order
        seed, progress label) the config is trained as it is, no search, from those seeds: what an
        ensemble's further members do (``wrappers.Ensemble``)."""
        t0 = time.perf_counter()
        self.fitted = False
        if valid is None or len(valid) == 0:
            train, valid = split_off_valid(train, seed)
        c = self.config
        with seeded(seed, c["threads"]) as rng:
            self.prepare(train)
            ev = missing_one_eval(self.schema, valid)
            known_v, target_v = known_mask(ev.queries.known, self.schema.n_values), torch.from_numpy(ev.queries.target)

            def evaluate(net: nn.Module) -> float:
                return ev.score(self.batched_logits(net, known_v, target_v).numpy())

            def start(cand: dict[str, Any]) -> tuple[Run, Schedule]:
                cfg = {**c, **cand}
                batches, loss, spe = self.batches(cfg)
                run = new_run(self.build(cfg), lr=cfg["lr"], weight_decay=cfg["weight_decay"], ema=float(cfg["ema"]),
                              grad_clip=float(cfg["grad_clip"]))
                run.batches, run.loss = batches, loss
                budget = float(cfg["budget_s"]) or math.inf
                eval_steps = int(cfg["eval_epochs"]) * spe if cfg["eval_epochs"] else int(cfg["eval_steps"])
                return run, Schedule.for_data(spe, max_steps=int(cfg["max_steps"]), eval_steps=eval_steps,
                                              patience=int(cfg["patience"]), max_epochs=int(cfg["epochs"]),
                                              budget_s=budget)

            def step(run: Run, sched: Schedule, until: int | None) -> FitResult:
                return self.train_loop(run, run.batches, run.loss, evaluate, rng, sched,
                                       until_step=until, progress=progress, desc=self.name)

            if reseed is not None:                              # the config as it is, other seeds
                torch.manual_seed(reseed[0])
                cands, win, log = [{}], 0, []
                run, sched = start({})
                self.train_loop(run, run.batches, run.loss, evaluate, np.random.default_rng(reseed[1]), sched,
                                progress=progress, desc=reseed[2])
            else:
                cands = self.candidates()
                win, run, log = successive_halving(cands, start, step, int(c["first_rung"]))
            self.config = {**c, **cands[win]}
            self.net = run.model.eval()
            self.after_fit(train, valid, ev, rng)
            self.net.eval()
            self.fitted = True
        self.fit_info = {**run.result.as_dict(), "seed": seed, "train_rows": len(train), "valid_rows": len(valid),
                         "selected": cands[win], "search": log if len(cands) > 1 else [],
                         "torch_threads": c["threads"] or torch.get_num_threads(),
                         "train_seconds": round(time.perf_counter() - t0, 3)}
        return self

    # ---- answering ------------------------------------------------------------------------------------
    def batched_logits(self, net: nn.Module | None, known: Tensor, target: Tensor, batch: int = 8192) -> Tensor:
        """float32 logits (n, V) of ``net`` (None: the fitted network), in batches."""
        net = self.net if net is None else net
        out = [torch.zeros(0, self.schema.n_values)]
        for s in range(0, len(target), batch):
            out.append(self.query_logits(net, known[s:s + batch], target[s:s + batch]).float())
        return torch.cat(out)

    def answer_logits(self, known: Tensor, target: Tensor) -> Tensor:
        """The answering logits of the fitted network (what the wrappers calibrate and average)."""
        return self.query_logits(self.net, known, target)

    def candidates_of(self, known: Tensor, target: Tensor) -> Tensor:
        """(B, V) bool: the target role's values that are not already known."""
        return self._role_values[target] & ~known

    def predict(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        """(n, V): softmax(logits) over each query's candidates; a query with none gets a zero row."""
        if not self.fitted:
            raise ModelError(f"{self.name}: call fit() (or load a model) before predict()")
        return softmax_answers(self, queries, np.ones(self.schema.n_roles), batch)

    known_columns = staticmethod(numpy_ops.known_columns)   # (n, V + extra) attention -> (n, L) over the knowns

    # ---- persistence --------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        if not self.fitted:
            raise ModelError(f"{self.name}: nothing to save before fit()")
        return {f"net.{k}": v for k, v in module_state(self.net).items()}

    def load_state(self, tensors: dict[str, np.ndarray], prefix: str = "net.") -> None:
        """Restore the network saved under ``prefix`` (an ensemble's other members: ``member<i>.``)."""
        self.net = self.build(self.config)
        load_module_state(self.net, {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)})
        self.net.eval()
        self.fitted = True


def softmax_answers(model: Any, queries: QueryBatch, temperature: np.ndarray, batch: int = 8192) -> np.ndarray:
    """(n, V): softmax(``model.answer_logits`` / T[target role]) over each query's candidates
    (``model.candidates_of``); a query without candidates gets a zero row. NaN from overflowing
    weights stays NaN, so the answer is refused as on the numpy path."""
    out = [np.zeros((0, model.schema.n_values))]
    with num_threads(model.config["threads"]), torch.inference_mode():
        for s in range(0, len(queries), batch):
            q = queries.slice(s, s + batch)
            known, target = known_mask(q.known, model.schema.n_values), torch.from_numpy(q.target)
            z = model.answer_logits(known, target).double() / torch.from_numpy(temperature)[target, None]
            candidates = model.candidates_of(known, target)
            p = torch.softmax(z.masked_fill(~candidates, float("-inf")), dim=1)
            out.append(p.masked_fill(~candidates.any(1, keepdim=True), 0.0).numpy())
    return np.concatenate(out)
