"""Loading a model folder: the stored reasoner's class, or its numpy answerer, from the registry.

This sits above the registry (``base`` defines the folder format, the registry knows the classes),
so loading a model never makes the base module depend on the plugins.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from safetensors import SafetensorError
from safetensors.numpy import load_file

from linkkb.ontology import ModelError, Schema

from .base import WEIGHTS_FILE, Reasoner, read_model_config
from .contract import ReasonerFailure, checked_predictor, probe_queries
from .registry import get_answerer, get_reasoner


def load_model(path: str | Path, schema: Schema | None = None, answer_only: bool = False) -> Reasoner:
    """Load a model folder. With ``schema``, refuse a model trained on another schema.

    ``answer_only=True`` says the model will only answer (``predict``, ``attention``): the reasoner
    family may then return a lighter model that answers the same way without importing torch
    (the answerer the reasoner's registration declares). ``LINKKB_TORCH_ANSWERS=1`` turns that off."""
    path = Path(path)
    meta = read_model_config(path)
    if schema is not None and meta["schema_fingerprint"] != schema.fingerprint:
        raise ModelError(f"model {path} was trained on schema {meta['schema'].get('name')!r} "
                         f"(fingerprint {meta['schema_fingerprint']}), not on {schema.name!r} "
                         f"({schema.fingerprint}); retrain it on this schema")
    answerer = None
    if answer_only and os.environ.get("LINKKB_TORCH_ANSWERS", "") in ("", "0"):
        answerer = get_answerer(meta["reasoner"])
    cls = get_reasoner(meta["reasoner"]) if answerer is None else None
    schema = schema or Schema.from_dict(meta["schema"])
    model = cls(schema, **meta.get("config", {})) if cls is not None else None
    try:
        tensors = load_file(str(path / WEIGHTS_FILE))
    except (SafetensorError, OSError, ValueError) as e:
        raise ModelError(f"{path / WEIGHTS_FILE} is corrupt: {e}") from None
    bad = [k for k, v in tensors.items() if v.dtype.kind == "f" and not np.isfinite(v).all()]
    if bad:
        what = "NaN" if any(np.isnan(tensors[k]).any() for k in bad) else "infinite values"
        raise ModelError(f"{path / WEIGHTS_FILE}: weights {', '.join(sorted(bad)[:3])} hold {what}; the model "
                         "is broken (a diverged or damaged training run): train it again")
    if answerer is not None:
        try:
            model = answerer(schema, meta.get("config", {}), tensors)
        except (KeyError, ValueError, IndexError):     # not a folder it can answer from: torch decides
            return load_model(path, schema, answer_only=False)
    else:
        try:
            model.load_state(tensors)
        except (KeyError, ValueError, RuntimeError) as e:
            raise ModelError(f"{path}: weights do not fit the {meta['reasoner']} model: {e}") from None
    model.fit_info = meta.get("fit_info", {})
    check_loaded(model, path)
    return model


def check_loaded(model: Reasoner, path: Path) -> None:
    """Ask a loaded model the probe queries (every role, every value known alone) and refuse it
    when an answer breaks the ``predict`` contract: weights that load but cannot answer (counts
    overflowing to infinity, a damaged file that still parses) are refused here, in one line,
    instead of answering zeros or garbage later."""
    if getattr(model, "kind", "static") != "static":     # temporal reasoners answer histories, not queries
        return
    try:
        with np.errstate(all="ignore"):                  # the refusal below says it; no numpy warnings
            checked_predictor(model, model.schema)(probe_queries(model.schema))
    except ReasonerFailure as e:
        raise ModelError(f"{path / WEIGHTS_FILE}: the stored {model.name} model gives invalid answers "
                         f"({e.error if isinstance(e.error, str) else e}); its weights are damaged: "
                         "train it again") from None
