"""Calibration, ensembles and expert mixtures as wrappers composed around plain networks.

A torch network (:class:`linkkb.reasoners.torch_base.TorchNetwork`) trains itself and answers with
the softmax of its logits. What the registered torch reasoners add on top is composed here, each
piece a layer around the one inside it:

    Ensemble(networks)   K networks of the chosen config (member i: torch seed 7919 seed + i, batch
                         order seed (seed, i)); its logits are the mean of the networks'
                         log-probabilities over each query's candidates (a geometric mean of answers)
    Calibrated(inner)    softmax(logits / T[target role]), T fitted on the validation missing-one
                         queries where it lowers the NLL (``"role"``: one per role, shrunk toward the
                         global one; ``"global"``: one for all; false: T = 1)
    Mixture(inner)       (1 - sum w) p + sum w_i p_i with the experts ``expert`` names (``lca``,
                         ``logreg``), fitted after the rest and kept where they lower the validation
                         NLL (:mod:`linkkb.reasoners.experts`)

:class:`TorchReasoner` is the registered form: ``Mixture(Calibrated(Ensemble(networks)))`` as its
config says (no Ensemble layer for one network), over its ``network`` class. Its folder is the one
format every layer adds to: the networks' weights (``net.*``, ``member<i>.*``), ``temperature`` and
the experts' arrays (``expert.*``), so the numpy answerer (``numpy_forward``) reads it unchanged.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, ClassVar

import numpy as np
import torch
from torch import Tensor

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema

from . import training
from .base import Reasoner
from .experts import Experts, experts_info, experts_state, fit_experts, load_experts, mix, parse_expert
from .loop_config import LoopConfig, check_types
from .torch_base import TorchNetwork, softmax_answers
from .torch_util import known_mask, missing_one_eval, split_off_valid
from .training import FitResult, fit_role_temperatures, fit_temperature, num_threads

CALIBRATIONS = ("role", "global")


class Ensemble:
    """Several networks of one config answering together (see the module docstring)."""

    def __init__(self, networks: list[TorchNetwork]) -> None:
        self.networks = networks
        self.schema = networks[0].schema
        self.fit_info: dict[str, Any] = {}

    @property
    def config(self) -> dict[str, Any]:
        return self.networks[0].config

    def fit(self, train: Dataset, valid: Dataset, seed: int = 0, progress: bool = False) -> "Ensemble":
        first = self.networks[0].fit(train, valid, seed, progress)
        for i, member in enumerate(self.networks[1:], 1):     # the config the first one chose, other seeds
            member.config = dict(first.config)
            member.fit(train, valid, seed, progress, reseed=(seed * 7919 + i, [seed, i], f"{first.name} member {i}"))
        self.fit_info = first.fit_info
        return self

    def candidates_of(self, known: Tensor, target: Tensor) -> Tensor:
        return self.networks[0].candidates_of(known, target)

    def answer_logits(self, known: Tensor, target: Tensor) -> Tensor:
        """The mean of the networks' log-probabilities over each query's candidates (-inf elsewhere)."""
        off = ~self.candidates_of(known, target)
        return torch.stack([torch.log_softmax(n.answer_logits(known, target).double().masked_fill(off, -math.inf), 1)
                            for n in self.networks]).mean(0)

    def state(self) -> dict[str, np.ndarray]:
        out = dict(self.networks[0].state())
        for i, member in enumerate(self.networks[1:], 1):
            out.update({f"member{i}.{k[4:]}": v for k, v in member.state().items()})
        return out

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        for i, network in enumerate(self.networks):
            network.load_state(tensors, "net." if i == 0 else f"member{i}.")


class Calibrated:
    """Answers of ``inner`` (anything with ``answer_logits``) at a temperature per target role."""

    def __init__(self, inner: Any, how: Any) -> None:
        if how not in (False, None, "") and how not in CALIBRATIONS:
            raise ModelError(f"calibrate must be 'global', 'role' or false, not {how!r}")
        self.inner, self.how, self.schema = inner, how, inner.schema
        self.temperature = np.ones(self.schema.n_roles)
        self.fit_info: dict[str, Any] = {}

    def fit(self, train: Dataset, valid: Dataset, seed: int = 0, progress: bool = False) -> "Calibrated":
        self.inner.fit(train, valid, seed, progress)
        ev = missing_one_eval(self.schema, valid)
        self.temperature = np.ones(self.schema.n_roles)
        nll_t = nll_1 = float("nan")
        if self.how and len(ev.true):
            known, target = known_mask(ev.queries.known, self.schema.n_values), torch.from_numpy(ev.queries.target)
            with num_threads(self.inner.config["threads"]):
                self.temperature, nll_t, nll_1 = self.calibrate(ev, known, target, self.how,
                                                                len(set(valid.object_ids.tolist())))
        self.fit_info = {"temperature": [round(float(t), 4) for t in self.temperature], "valid_nll": nll_t,
                         "valid_nll_t1": nll_1}
        return self

    def calibrate(self, ev: Any, known: Tensor, target: Tensor, how: str,
                  n_objects: int | None = None) -> tuple[np.ndarray, float, float]:
        """Temperatures per target role from the validation missing-one queries: ``"role"`` one T
        per role (the roles' confidence differs: one shared T fitted to nearly deterministic roles
        sharpens the pure-noise ones too; shrunk toward the global T when ``n_objects``, the validation
        objects, are few), ``"global"`` one T for all (logreg's default)."""
        R, true = self.schema.n_roles, torch.from_numpy(ev.true)
        with torch.inference_mode():
            logits = batched(self.inner.answer_logits, known, target, self.schema.n_values)
        cand = self.inner.candidates_of(known, target)
        if how == "role":
            return fit_role_temperatures(logits, cand, true, target, R, n_objects=n_objects)
        t, nll_t, nll_1 = fit_temperature(logits, cand, true)
        return np.full(R, t if nll_t < nll_1 else 1.0), min(nll_t, nll_1), nll_1

    def predict(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        return softmax_answers(self.inner, queries, self.temperature, batch)

    def state(self) -> dict[str, np.ndarray]:
        return {**self.inner.state(), "temperature": np.asarray(self.temperature, dtype=np.float64)}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        if "temperature" not in tensors:
            raise KeyError("weights lack 'temperature'")
        t = np.asarray(tensors["temperature"], dtype=np.float64)
        if t.shape != (self.schema.n_roles,):
            raise ValueError(f"temperature has shape {t.shape}, the schema needs ({self.schema.n_roles},)")
        self.temperature = t
        self.inner.load_state(tensors)


class Mixture:
    """Answers of ``inner`` mixed with the experts ``spec`` names (none kept: ``inner``'s own)."""

    def __init__(self, inner: Any, spec: Any) -> None:
        parse_expert(spec)
        self.inner, self.spec, self.schema = inner, spec, inner.schema
        self.experts: Experts = []
        self.fit_info: dict[str, Any] = {}

    def fit(self, train: Dataset, valid: Dataset, seed: int = 0, progress: bool = False) -> "Mixture":
        self.inner.fit(train, valid, seed, progress)
        self.experts = []
        ev = missing_one_eval(self.schema, valid)
        self.experts, log = fit_experts(self.spec, self.schema, train, valid, ev.queries, ev.true,
                                        self.inner.predict(ev.queries), seed)
        self.fit_info = {"experts": experts_info(self.experts), "expert_search": log}
        return self

    def predict(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        return mix(self.inner.predict(queries, batch), queries, self.experts)

    def state(self) -> dict[str, np.ndarray]:
        return {**self.inner.state(), **experts_state(self.experts)}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        self.inner.load_state(tensors)
        self.experts = load_experts(self.schema, tensors)


def batched(logits: Callable[[Tensor, Tensor], Tensor], known: Tensor, target: Tensor, n_values: int,
            batch: int = 8192) -> Tensor:
    """float32 ``logits(known, target)`` (n, V) in batches."""
    out = [torch.zeros(0, n_values)]
    for s in range(0, len(target), batch):
        out.append(logits(known[s:s + batch], target[s:s + batch]).float())
    return torch.cat(out)


class TorchReasoner(Reasoner):
    """A registered torch reasoner: ``Mixture(Calibrated(Ensemble(networks)))`` over ``network``.

    What the first network has (its module ``net``, ``query_logits``, ``attention`` ...) is read
    through, so a fitted reasoner answers and explains as its network does."""

    #: the plain network class (a :class:`TorchNetwork`) the layers wrap
    network: ClassVar[type[TorchNetwork]]
    #: whether ``config["ensemble"] > 1`` is meaningful (the networks whose answers are their logits alone;
    #: TuckER+'s combination and TuckER's class table are fitted for one network)
    ensembles: ClassVar[bool] = False

    def __init__(self, schema: Schema, **config: Any) -> None:
        super().__init__(schema, **config)
        check_types(LoopConfig, self.config, self.name)      # the loop's settings (LOOP_DEFAULTS), typed
        k = self.config["ensemble"]
        if int(k) < 1 or (int(k) > 1 and not self.ensembles):
            raise ModelError(f"{self.name}: ensemble must be 1" + ("" if not self.ensembles else " or more")
                             + f", not {k!r}")
        self._train_loop: Callable[..., FitResult] = training.train
        try:
            self.compose()
        except ModelError as e:
            raise ModelError(f"{self.name}: {e}" if not str(e).startswith(f"{self.name}:") else str(e)) from None

    def compose(self) -> None:
        """Build the layers for the current config (fresh, unfitted networks)."""
        self.networks = [self.network(self.schema, name=self.name, **self.config)
                         for _ in range(int(self.config["ensemble"]))]
        for n in self.networks:
            n.train_loop = self._train_loop
        core = self.networks[0] if len(self.networks) == 1 else Ensemble(self.networks)
        self.calibrated = Calibrated(core, self.config["calibrate"])
        self.mixture = Mixture(self.calibrated, self.config["expert"])
        self.fitted = False

    def fit(self, train: Dataset, valid: Dataset | None = None, seed: int = 0, progress: bool = False):
        t0 = time.perf_counter()
        if valid is None or len(valid) == 0:
            train, valid = split_off_valid(train, seed)
        self.compose()
        self.mixture.fit(train, valid, seed, progress)
        self.config = dict(self.networks[0].config)             # with the values the search chose
        self.fitted = True
        net = self.networks[0].fit_info
        self.fit_info = {**{k: v for k, v in net.items() if k not in ("torch_threads", "train_seconds")},
                         **self.calibrated.fit_info, "torch_threads": net["torch_threads"], **self.mixture.fit_info,
                         "train_seconds": round(time.perf_counter() - t0, 3)}
        return self

    def predict(self, queries: QueryBatch, batch: int = 8192) -> np.ndarray:
        """(n, V): the calibrated answers mixed with the experts (see the module docstring)."""
        if not self.fitted:
            raise ModelError(f"{self.name}: call fit() (or load a model) before predict()")
        return self.mixture.predict(queries, batch)

    def answer_logits(self, known: Tensor, target: Tensor) -> Tensor:
        """The logits the temperature divides: the network's, or the ensemble's mean log-probabilities."""
        return self.calibrated.inner.answer_logits(known, target)

    # ---- the layers' parts, by their old names ---------------------------------------------------------
    @property
    def net(self) -> Any:
        return self.networks[0].net

    @property
    def members(self) -> list:
        return [n.net for n in self.networks if n.net is not None]

    @property
    def temperature(self) -> np.ndarray:
        return self.calibrated.temperature

    @temperature.setter
    def temperature(self, value: np.ndarray) -> None:
        self.calibrated.temperature = np.asarray(value, dtype=np.float64)

    @property
    def experts(self) -> Experts:
        return self.mixture.experts

    @experts.setter
    def experts(self, value: Experts) -> None:
        self.mixture.experts = value

    @property
    def train_loop(self) -> Callable[..., FitResult]:
        return self._train_loop

    @train_loop.setter
    def train_loop(self, loop: Callable[..., FitResult]) -> None:
        self._train_loop = loop
        for n in self.networks:
            n.train_loop = loop

    def __getattr__(self, name: str) -> Any:
        networks = self.__dict__.get("networks")
        if name.startswith("__") or not networks:
            raise AttributeError(name)
        for layer in (self.__dict__.get("calibrated"), networks[0]):
            if layer is not None and hasattr(layer, name):
                return getattr(layer, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    # ---- persistence --------------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        if not self.fitted:
            raise ModelError(f"{self.name}: nothing to save before fit()")
        return self.mixture.state()

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        self.compose()
        self.mixture.load_state(tensors)
        self.fitted = True
