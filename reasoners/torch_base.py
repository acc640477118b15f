"""The small base class of every torch reasoner (LINK-AE, LINK-AR, TuckER, TuckER+, logreg).

A torch reasoner is a network that maps a query (a set of known value ids and a target role) to one
logit per value id. Everything else is shared and lives here:

    fit       seeded(seed) -> choose a config by successive halving on validation MRR
              (training.successive_halving over ``config["search"]``) -> train the winner to its
              early-stopping point -> fit a temperature per target role on validation where it lowers the NLL
              -> with ``expert="lca"`` (or ``"lca+logreg"``), fit the experts and their mixing weights on
              validation (``experts.fit_experts``; kept only where they lower the validation NLL by >= 0.5%)
    predict   p = softmax(logits / T_role) over the target role's values that are not already known,
              mixed (1 - sum w) p + sum w_i p_i with the experts; with ``ensemble`` K > 1 (link-ae,
              link-ar) K - 1 more networks are trained with the chosen config (member i: torch seed
              7919 seed + i, batch order seed (seed, i)) and the logits are the mean of their
              log-probabilities over the candidates (calibrated and mixed as one network's)
    save      the network's weights (the other members' as ``member<i>.``), the temperature and the
              experts (safetensors), the chosen config (JSON)

A subclass says only what is its own (see ``LinkAE`` for the shortest complete example):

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
from typing import Any, Callable, ClassVar, Iterable

import numpy as np
import torch
from torch import Tensor, nn

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema

from .base import Reasoner
from .experts import Experts, experts_info, experts_state, fit_experts, load_experts, mix, parse_expert
from .loop_config import LoopConfig, check_types
from .torch_util import known_mask, load_module_state, missing_one_eval, module_state, split_off_valid
from . import numpy_ops, training
from .training import FitResult, Run, Schedule, fit_role_temperatures, fit_temperature, new_run, num_threads, seeded, successive_halving

Batches = Callable[[np.random.Generator], Iterable[Any]]
LossFn = Callable[[nn.Module, Any], Tensor]

class TorchReasoner(Reasoner):
    """Base of the torch reasoners: one fit (search, train, calibrate), one predict, one save format."""

    #: whether ``config["ensemble"] > 1`` is meaningful (the networks whose answers are their logits alone;
    #: TuckER+'s combination and TuckER's class table are fitted for one network)
    ensembles: ClassVar[bool] = False

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        check_types(LoopConfig, self.config, self.name)      # the loop's settings (LOOP_DEFAULTS), typed
        if int(self.config["ensemble"]) < 1 or (int(self.config["ensemble"]) > 1 and not self.ensembles):
            raise ModelError(f"{self.name}: ensemble must be 1" + ("" if not self.ensembles else " or more")
                             + f", not {self.config['ensemble']!r}")
        bad = set(self.config["search"]) - set(self.default_config()) - {"search"}
        if bad:
            raise ModelError(f"{self.name}: search over unknown config keys {sorted(bad)}")
        self.temperature = np.ones(schema.n_roles)    # per target role, fitted on validation
        self._role_values = torch.from_numpy(schema.value_role[None, :] == np.arange(schema.n_roles)[:, None])
        try:
            parse_expert(self.config["expert"])
        except ModelError as e:
            raise ModelError(f"{self.name}: {e}") from None
        self.net: nn.Module | None = None     # built by fit or load_state (building draws random weights)
        self.members: list[nn.Module] = []    # the ensemble (``config["ensemble"]``), self.net first
        self.experts: Experts = []            # (expert, weight) mixed into the answers (experts.py)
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

    # ---- fitting ------------------------------------------------------------------------------------------
    def candidates(self) -> list[dict[str, Any]]:
        """The grid of ``config["search"]``: one dict of overrides per combination, in grid order."""
        grid = self.config["search"]
        keys = list(grid)
        return [dict(zip(keys, vals)) for vals in itertools.product(*(grid[k] for k in keys))] or [{}]

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False):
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
                return ev.score(self._batched_logits(net, known_v, target_v).numpy())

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

            cands = self.candidates()
            win, run, log = successive_halving(cands, start, step, int(c["first_rung"]))
            self.config = {**c, **cands[win]}
            self.net = run.model
            self.members = [self.net]
            for i in range(1, int(c["ensemble"])):          # the chosen config again, other seeds
                torch.manual_seed(seed * 7919 + i)
                extra, sched = start(cands[win])
                self.train_loop(extra, extra.batches, extra.loss, evaluate, np.random.default_rng([seed, i]), sched,
                                progress=progress, desc=f"{self.name} member {i}")
                self.members.append(extra.model.eval())
            self.net.eval()
            self.after_fit(train, valid, ev, rng)
            self.net.eval()
            self.temperature = np.ones(self.schema.n_roles)
            nll_t = nll_1 = float("nan")
            if c["calibrate"] and len(ev.true):
                n_objects = len(set(valid.object_ids.tolist()))
                self.temperature, nll_t, nll_1 = self.calibrate(ev, known_v, target_v, c["calibrate"], n_objects)
            self.fitted = True
            self.experts = []                 # the network alone answers the validation queries below
            self.experts, expert_log = fit_experts(c["expert"], self.schema, train, valid, ev.queries, ev.true,
                                                   self.predict(ev.queries), seed)
        self.fit_info = {**run.result.as_dict(), "seed": seed, "train_rows": len(train), "valid_rows": len(valid),
                         "selected": cands[win], "search": log if len(cands) > 1 else [],
                         "temperature": [round(float(t), 4) for t in self.temperature], "valid_nll": nll_t,
                         "valid_nll_t1": nll_1, "torch_threads": c["threads"] or torch.get_num_threads(),
                         "experts": experts_info(self.experts), "expert_search": expert_log,
                         "train_seconds": round(time.perf_counter() - t0, 3)}
        return self

    def calibrate(self, ev: Any, known: Tensor, target: Tensor, how: str,
                  n_objects: int | None = None) -> tuple[np.ndarray, float, float]:
        """Temperatures per target role from the validation missing-one queries: ``"role"`` one T
        per role (the roles' confidence differs: one shared T fitted to nearly deterministic roles
        sharpens the pure-noise ones too; shrunk toward the global T when ``n_objects``, the validation
        objects, are few), ``"global"`` one T for all (logreg's default)."""
        R, true = self.schema.n_roles, torch.from_numpy(ev.true)
        with torch.inference_mode():
            logits = self._batched_logits(None, known, target)
        cand = self._role_values[target] & ~known
        if how == "role":
            return fit_role_temperatures(logits, cand, true, target, R, n_objects=n_objects)
        if how != "global":
            raise ModelError(f"{self.name}: calibrate must be 'global', 'role' or false, not {how!r}")
        t, nll_t, nll_1 = fit_temperature(logits, cand, true)
        return np.full(R, t if nll_t < nll_1 else 1.0), min(nll_t, nll_1), nll_1

    def after_fit(self, train: Dataset, valid: Dataset, ev: Any, rng: np.random.Generator) -> None:
        """Hook for a second stage after the network is chosen (TuckER+ fits its combination)."""

    # ---- answering ------------------------------------------------------------------------------------
    def _batched_logits(self, net: nn.Module | None, known: Tensor, target: Tensor, batch: int = 8192) -> Tensor:
        """Logits (n, V) of ``net``, or of the fitted ensemble when ``net`` is None (``answer_logits``)."""
        out = [torch.zeros(0, self.schema.n_values)]
        for s in range(0, len(target), batch):
            k, t = known[s:s + batch], target[s:s + batch]
            out.append((self.query_logits(net, k, t) if net is not None else self.answer_logits(k, t)).float())
        return torch.cat(out)

    def answer_logits(self, known: Tensor, target: Tensor) -> Tensor:
        """The answering logits: the network's, or with several ``members`` the mean of their
        log-probabilities over each query's candidates (a geometric mean of their answers, which one
        temperature then calibrates; -inf outside the candidates)."""
        members = self.members or [self.net]
        if len(members) == 1:
            return self.query_logits(members[0], known, target)
        off = ~(self._role_values[target] & ~known)
        return torch.stack([torch.log_softmax(self.query_logits(m, known, target).double().masked_fill(off, float("-inf")), 1)
                            for m in members]).mean(0)

    def _logits(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        """Raw logits (n, V) (before the temperature), batched."""
        with num_threads(self.config["threads"]), torch.inference_mode():
            known = known_mask(queries.known, self.schema.n_values)
            return self._batched_logits(None, known, torch.from_numpy(queries.target), batch).numpy()

    def predict(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        """(n, V): softmax(logits / T[target role]) over each query's candidates (target role values not already
        known); a query with no candidates gets a zero row."""
        if not self.fitted:
            raise ModelError(f"{self.name}: call fit() (or load a model) before predict()")
        out = [np.zeros((0, self.schema.n_values))]
        with num_threads(self.config["threads"]), torch.inference_mode():
            for s in range(0, len(queries), batch):
                q = queries.slice(s, s + batch)
                known, target = known_mask(q.known, self.schema.n_values), torch.from_numpy(q.target)
                z = self.answer_logits(known, target).double() / torch.from_numpy(self.temperature)[target, None]
                candidates = self._role_values[target] & ~known
                p = torch.softmax(z.masked_fill(~candidates, float("-inf")), dim=1)
                # only a query without candidates gets a zero row; NaN from overflowing weights stays
                # NaN, so the answer is refused as on the numpy path
                out.append(p.masked_fill(~candidates.any(1, keepdim=True), 0.0).numpy())
        return mix(np.concatenate(out), queries, self.experts)

    known_columns = staticmethod(numpy_ops.known_columns)   # (n, V + extra) attention -> (n, L) over the knowns

    # ---- persistence --------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        if not self.fitted:
            raise ModelError(f"{self.name}: nothing to save before fit()")
        members = self.members or [self.net]
        return {**{f"net.{k}": v for k, v in module_state(self.net).items()},
                **{f"member{i}.{k}": v for i, m in enumerate(members[1:], 1) for k, v in module_state(m).items()},
                "temperature": np.asarray(self.temperature, dtype=np.float64),
                **experts_state(self.experts)}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        if "temperature" not in tensors:
            raise KeyError("weights lack 'temperature'")
        t = np.asarray(tensors["temperature"], dtype=np.float64)
        if t.shape != (self.schema.n_roles,):
            raise ValueError(f"temperature has shape {t.shape}, the schema needs ({self.schema.n_roles},)")
        self.temperature = t
        self.experts = load_experts(self.schema, tensors)
        self.net = self.build(self.config)
        load_module_state(self.net, {k[4:]: v for k, v in tensors.items() if k.startswith("net.")})
        self.members = [self.net]
        for i in range(1, int(self.config.get("ensemble", 1))):
            m, pre = self.build(self.config), f"member{i}."
            load_module_state(m, {k[len(pre):]: v for k, v in tensors.items() if k.startswith(pre)})
            self.members.append(m)
        self.fitted = True
