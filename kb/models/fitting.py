"""Fitting a reasoner on all of a data set, the way a robot deploys it.

The model learns from every observation except two object-level splits: a validation split for
early stopping and model selection (``valid``; by default 10% of the objects when there are at
least 20, else none) and, only when asked, a test split (``holdout``) whose missing-one MRR is
reported. (The evaluation harness, not this, is where reasoners are compared: it uses 70/15/15
splits over seeds.)
"""

from __future__ import annotations

from typing import Any

from linkkb.ontology import Dataset, LinkKBError, ReasonerError
from linkkb.ontology.numbers import float_arg, seed_arg
from linkkb.reasoners.contract import ReasonerFailure, checked_predictor, probe_queries
from linkkb.reasoners.metrics import missing_one, quick_mrr

#: Validation fraction used when the data has at least MIN_OBJECTS_FOR_VALID objects.
DEFAULT_VALID = 0.1
MIN_OBJECTS_FOR_VALID = 20


def check_options(seed: Any = 0, valid: Any = None, holdout: Any = 0.0) -> tuple[int, float | None, float]:
    """The training options checked (one clear error each): a seed in [0, 2**32), fractions in [0, 1)."""
    seed = seed_arg(seed)
    if valid is not None:
        valid = float_arg(valid, "valid (the validation fraction)", 0.0, 1.0, high_open=True)
    return seed, valid, float_arg(holdout, "holdout (the test fraction)", 0.0, 1.0, high_open=True)


def fit(name: str, data: Dataset, seed: int = 0, valid: float | None = None, holdout: float = 0.0,
        progress: bool = False, distributed: bool = False, **config: Any) -> tuple[Any, dict]:
    """(trained reasoner, info) for reasoner ``name`` on ``data``. ``info`` has the split sizes and,
    for the validation split and a holdout, ``valid_queries`` / ``valid_mrr`` and ``holdout_queries`` /
    ``holdout_mrr`` (missing-one, unfiltered). Every answer those take is checked against the
    ``predict`` contract (and so are probe queries covering every value), so a model that breaks it
    is refused here, before it is stored; a failing ``fit`` is a ``ReasonerFailure`` naming the reasoner.
    ``distributed``: train data-parallel over the process group torchrun set up, each process on
    its shard of the training split (:mod:`linkkb.reasoners.distributed`); every process gets the model."""
    from linkkb.reasoners.base import applies
    from linkkb.reasoners.contract import guarded
    from linkkb.reasoners.registry import get_reasoner

    seed, valid, holdout = check_options(seed, valid, holdout)
    cls = get_reasoner(name, kind="static")   # unknown, broken or temporal: refused before any work
    if len(data) == 0:
        raise ReasonerError(f"cannot train {name!r}: there are no observations")
    try:
        model = cls(data.schema, **config)
    except LinkKBError:
        raise
    except Exception as e:
        raise ReasonerFailure(name, "construction", e) from e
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
        guarded(name, model.fit, train, val if len(val) else None, seed=seed, progress=progress, stage="fit")
    info: dict[str, Any] = {"seed": seed, "objects": n_objects, "train": len(train), "valid": len(val),
                            "holdout": len(test)}
    if distributed:
        info["distributed"] = model.fit_info["distributed"]
    predict = checked_predictor(model, data.schema)
    predict(probe_queries(data.schema))     # a model that answers outside the contract is never kept
    for split, part in (("valid", val), ("holdout", test)):
        if len(part):
            batch, true, _ = missing_one(part)
            info[f"{split}_queries"] = len(true)
            info[f"{split}_mrr"] = float(quick_mrr(predict(batch), data.schema, batch, true))
    oof = model.fit_info.get("out_of_fold")
    if oof:                                 # validated by folds: its validation objects also trained it
        info.update(folds=int(oof["folds"]), valid=len(train) + len(val), valid_queries=int(oof["queries"]),
                    valid_mrr=float(oof["mrr"]))
    return model, info
