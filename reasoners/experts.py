"""Experts a torch reasoner mixes into its answers: ``p = (1 - sum w) p_net + sum_i w_i p_i``.

Why: on worlds with few objects per class the networks are not the best model of every role. A
latent-class mixture (``lca``) learns more from scarce data, and per-role logistic regression
(``logreg``) is the bar the networks must clear; where the validation split says one of them
answers some queries better, a little of it in the mix helps (DEV: experiments/latent-class-dev.md).

``expert`` in a torch reasoner's config names them: ``"lca"``, ``"lca+logreg"`` or false. After the
network is trained and calibrated, each expert is fitted on the same training and validation data,
and the weights are chosen on a grid (steps of 0.1, the experts together at most 0.8) by the
validation missing-one NLL. The experts are kept only when that NLL is at least ``EXPERT_MARGIN``
below the network's own: a smaller gain on 15% of the objects is noise that costs test MRR (the DEV
runs: experiments/README.md). An expert with weight 0 is dropped.

The experts' arrays are saved in the reasoner's own safetensors under ``expert.<name>.`` (and
``expert.weights``), so a model folder stays one network, one file. ``load_experts`` rebuilds them for
the torch reasoner or, for an answer-only model, without torch (``lca`` is numpy; ``logreg`` answers
through ``numpy_forward``).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from linkkb.ontology import Dataset, ModelError, QueryBatch, Schema

from .base import Reasoner

#: the experts a torch reasoner's ``expert`` config may name, in mixing order
EXPERT_NAMES = ("lca", "logreg")
#: the experts are kept only where they lower the validation NLL by at least this fraction
EXPERT_MARGIN = 0.005
WEIGHT_STEP, MAX_WEIGHT = 0.1, 0.8
#: the experts learn from at most this many training observations (a seeded sample above it): lca's EM
#: and logreg's 1-N examples are dense in the rows, and at 1M rows they would cost hours and GiBs for
#: tables that 20,000 rows estimate as well (every world measured so far has fewer than 3,000)
EXPERT_MAX_ROWS = 20_000
#: the experts' own config, over their defaults. logreg as an expert trains one L2 and stops after 3
#: flat validations: its validation MRR peaks at the first or second validation whatever the L2, so
#: the L2 search and the longer patience give the same test MRR in a third of the time
#: (experiments/expert-logreg-config-dev.txt). ``logreg`` on its own keeps its L2 search.
EXPERT_CONFIG: dict[str, dict[str, Any]] = {"logreg": {"search": {}, "l2": 1e-5, "patience": 3}}

Experts = list[tuple[Reasoner, float]]


def parse_expert(spec: Any) -> tuple[str, ...]:
    """``"lca+logreg"`` -> ("lca", "logreg"); false or None -> (). Raises ModelError on other names."""
    if spec in (False, None, ""):
        return ()
    names = tuple(str(spec).split("+"))
    if not set(names) <= set(EXPERT_NAMES) or len(set(names)) < len(names):
        raise ModelError(f"expert must be 'lca', 'logreg', 'lca+logreg' or false, not {spec!r}")
    return names


def weight_grid(n: int) -> list[tuple[float, ...]]:
    """Every weight vector for ``n`` experts on the grid, the all-zero one first."""
    steps = range(int(round(MAX_WEIGHT / WEIGHT_STEP)) + 1)
    return [tuple(round(s * WEIGHT_STEP, 10) for s in c) for c in itertools.product(steps, repeat=n)
            if sum(c) * WEIGHT_STEP <= MAX_WEIGHT + 1e-9]


def fit_experts(spec: Any, schema: Schema, train: Dataset, valid: Dataset, queries: QueryBatch, true: np.ndarray,
                p_model: np.ndarray, seed: int, margin: float = EXPERT_MARGIN) -> tuple[Experts, list[dict]]:
    """Fit the experts ``spec`` names and choose their weights on the validation ``queries`` (with
    ``true`` values and the model's own probabilities ``p_model``). Returns (the kept experts with
    their weights, the validation NLL of every weight vector)."""
    from .registry import create

    names = parse_expert(spec)
    if not names or not len(true):
        return [], []
    if len(train) > EXPERT_MAX_ROWS:
        keep = np.sort(np.random.default_rng([seed, 0xE8]).choice(len(train), EXPERT_MAX_ROWS, replace=False))
        train = train.subset(keep, "train")
    fitted = [create(n, schema, **EXPERT_CONFIG.get(n, {})).fit(train, valid, seed=seed) for n in names]
    rows = np.arange(len(true))
    p_true = [p_model[rows, true]] + [m.predict(queries)[rows, true] for m in fitted]
    log = []
    for w in weight_grid(len(names)):
        p = (1.0 - sum(w)) * p_true[0] + sum(wi * pi for wi, pi in zip(w, p_true[1:]))
        log.append({"weights": dict(zip(names, w)), "valid_nll": round(float(-np.log(np.maximum(p, 1e-12)).mean()), 5)})
    best = min(log, key=lambda e: e["valid_nll"])
    if best["valid_nll"] > (1.0 - margin) * log[0]["valid_nll"]:
        return [], log
    return [(m, float(best["weights"][n])) for m, n in zip(fitted, names) if best["weights"][n] > 0], log


def experts_info(experts: Experts) -> dict[str, dict[str, Any]]:
    """For ``fit_info``: each kept expert's weight and the config its own validation chose."""
    return {m.name: {"weight": w, "selected": m.fit_info.get("selected", {})} for m, w in experts}


def mix(p_model: np.ndarray, queries: QueryBatch, experts: Experts) -> np.ndarray:
    """``(1 - sum w) p_model + sum w_i p_i`` (all are distributions over the same candidates)."""
    if not experts:
        return p_model
    out = (1.0 - sum(w for _, w in experts)) * p_model
    for m, w in experts:
        out = out + w * m.predict(queries)
    return out


def experts_state(experts: Experts) -> dict[str, np.ndarray]:
    """The experts' arrays for the reasoner's safetensors: ``expert.<name>.<key>`` and ``expert.weights``
    (one per name in ``EXPERT_NAMES``, 0 for an expert not kept)."""
    if not experts:
        return {}
    out = {f"expert.{m.name}.{k}": np.asarray(v) for m, _ in experts for k, v in m.state().items()}
    weights = dict((m.name, w) for m, w in experts)
    out["expert.weights"] = np.array([weights.get(n, 0.0) for n in EXPERT_NAMES], dtype=np.float64)
    return out


def load_experts(schema: Schema, tensors: dict[str, np.ndarray], answer_only: bool = False) -> Experts:
    """The experts saved in a reasoner's arrays ([] when it has none). ``answer_only``: never import
    torch (logreg then answers through ``numpy_forward``)."""
    if "expert.weights" not in tensors:
        return []
    weights = np.asarray(tensors["expert.weights"], dtype=np.float64).reshape(-1)
    if weights.shape != (len(EXPERT_NAMES),) or not np.all(np.isfinite(weights)) or weights.min() < 0 \
            or not 0.0 < weights.sum() <= 1.0:
        raise ValueError(f"expert weights {weights.tolist()} are not {len(EXPERT_NAMES)} weights in [0, 1] "
                         "that sum to at most 1")
    out: Experts = []
    for name, w in zip(EXPERT_NAMES, weights):
        if w <= 0:
            continue
        sub = {k[len(f"expert.{name}."):]: v for k, v in tensors.items() if k.startswith(f"expert.{name}.")}
        out.append((_expert_model(name, schema, sub, answer_only), float(w)))
    return out


def _expert_model(name: str, schema: Schema, tensors: dict[str, np.ndarray], answer_only: bool) -> Reasoner:
    """An expert rebuilt from its arrays, found by name in the registry (so the torch base, which
    mixes experts in, never imports a concrete reasoner); its numpy answerer when ``answer_only``."""
    from .registry import create, get_answerer

    answerer = get_answerer(name) if answer_only else None
    if answerer is not None:
        return answerer(schema, {}, tensors)
    model = create(name, schema)
    model.load_state(tensors)
    return model
