"""Fitting a reasoner on all of a data set, the way a robot deploys it.

The model learns from every observation except two object-level splits: a validation split for
early stopping and model selection (``valid``; by default 10% of the objects when there are at
least 20, else none) and, only when asked, a test split (``holdout``) whose missing-one MRR is
reported. (The evaluation harness, not this, is where reasoners are compared: it uses 70/15/15
splits over seeds.)
"""

from __future__ import annotations

from typing import Any

from linkkb.ontology import Dataset, ReasonerError

#: Validation fraction used when the data has at least MIN_OBJECTS_FOR_VALID objects.
DEFAULT_VALID = 0.1
MIN_OBJECTS_FOR_VALID = 20


def fit(name: str, data: Dataset, seed: int = 0, valid: float | None = None, holdout: float = 0.0,
        progress: bool = False, distributed: bool = False, **config: Any) -> tuple[Any, dict]:
    """(trained reasoner, info) for reasoner ``name`` on ``data``. ``info`` has the split sizes and,
    with a holdout, ``holdout_queries`` and ``holdout_mrr`` (missing-one, unfiltered).
    ``distributed``: train data-parallel over the process group torchrun set up, each process on
    its shard of the training split (:mod:`linkkb.reasoners.distributed`); every process gets the model."""
    from linkkb.reasoners.base import applies
    from linkkb.reasoners.registry import create

    if len(data) == 0:
        raise ReasonerError(f"cannot train {name!r}: there are no observations")
    model = create(name, data.schema, **config)
    if not applies(model, data.name):
        raise ReasonerError(f"reasoner {name!r} applies only to {', '.join(model.applies_to)}, "
                            f"not to data {data.name!r}")
    n_objects = len(set(data.object_ids.tolist()))
    if valid is None:
        valid = DEFAULT_VALID if n_objects >= MIN_OBJECTS_FOR_VALID else 0.0
    if not (0 <= valid < 1 and 0 <= holdout < 1 and valid + holdout < 1):
        raise ReasonerError(f"valid ({valid}) and holdout ({holdout}) must be fractions in [0, 1) "
                            "that leave data to train on")
    train, val, test = data.split(seed=seed, fractions=(1 - valid - holdout, valid, holdout))
    if len(train) == 0:
        raise ReasonerError(f"too few objects ({n_objects}) to keep valid/holdout splits and still train")
    if distributed:
        from linkkb.reasoners import distributed as ddp

        ddp.fit(model, train, val if len(val) else None, seed=seed, progress=progress, ctx=ddp.init_from_env())
    else:
        model.fit(train, val if len(val) else None, seed=seed, progress=progress)
    info: dict[str, Any] = {"seed": seed, "objects": n_objects, "train": len(train), "valid": len(val),
                            "holdout": len(test)}
    if distributed:
        info["distributed"] = model.fit_info["distributed"]
    if len(test):
        from linkkb.reasoners.metrics import missing_one, quick_mrr

        batch, true, _ = missing_one(test)
        info["holdout_queries"] = len(true)
        info["holdout_mrr"] = float(quick_mrr(model.predict(batch), data.schema, batch, true))
    return model, info
