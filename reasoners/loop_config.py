"""The training-loop settings every torch reasoner has, as a typed dataclass with its defaults in view,
and the type check a config given by a user (``--set epochs=20``, ``create(name, schema, lr=...)``)
goes through, so ``epochs="x"`` is one clear line when the reasoner is made, not a traceback in the
middle of training.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any

from linkkb.ontology import ModelError


@dataclass
class LoopConfig:
    """Training-loop settings (each reasoner overrides some of them in its ``default_config``)."""

    lr: float = 1e-3
    weight_decay: float = 0.0
    batch_size: int = 256
    ema: float = 0.0
    max_steps: int = 4000           # cap on optimiser steps
    epochs: int = 1000              # cap on epochs (the schedule is in steps; see training.Schedule)
    eval_steps: int = 100           # validate every max(1 epoch, this many steps)
    eval_epochs: int = 0            # if > 0: validate every this many epochs instead (the recipes' cadence)
    patience: int = 6               # validations without improvement before stopping
    budget_s: float = 0.0           # wall-clock cap of one fit in seconds (0: none)
    search: dict[str, list] = field(default_factory=dict)   # config key -> candidate values, chosen on validation
    first_rung: int = 300           # steps every search candidate trains before the first halving
    calibrate: "str | bool" = "role"   # temperature on validation where it lowers the NLL: "role", "global", false
    threads: int = 1                # torch intra-op threads while fitting and answering (0: torch's setting)
    expert: "str | bool" = False    # "lca", "logreg", "lca+logreg": experts mixed in, weights chosen on validation
    grad_clip: float = 0.0          # clip the gradient norm to this each step (0: never; the LINK code: 1.0)
    ensemble: int = 1               # networks of different training seeds, their log-probabilities averaged


#: the defaults as the plain dict a reasoner's ``default_config`` merges (JSON-serialisable)
LOOP_DEFAULTS: dict[str, Any] = dataclasses.asdict(LoopConfig())

_NUMBERS = {int: Integral, float: Real}


def check_types(config_class: type, config: dict[str, Any], who: str) -> None:
    """Refuse (``ModelError``, one line) a value of ``config`` whose key is a field of ``config_class``
    and whose type is not the field's: an int where an int is declared (not a bool), a number where
    a float is, a dict where a dict is; unions of those take any of them."""
    hints = typing.get_type_hints(config_class)
    for key, value in config.items():
        want = hints.get(key)
        if want is None:
            continue
        options = typing.get_args(want) if typing.get_origin(want) in (typing.Union, types.UnionType) else (want,)
        if not any(_fits(value, o) for o in options):
            names = " or ".join(getattr(typing.get_origin(o) or o, "__name__", str(o)) for o in options)
            raise ModelError(f"{who}: config {key!r} must be {names}, not {type(value).__name__} {value!r}"[:200])


def _fits(value: Any, want: Any) -> bool:
    base = typing.get_origin(want) or want
    if isinstance(value, bool):
        return base is bool
    if base in _NUMBERS:
        return isinstance(value, _NUMBERS[base])
    return isinstance(value, base) if isinstance(base, type) else True
