"""The KB's reasoners: models trained here or loaded from ``DIR/models/<name>/``, each with what it
was trained on (so a stored model trained on other data is reported stale) and its weights' hash (the
provenance of every answer written back).

Stored models load with ``answer_only=True``: the reasoner package then decides whether it can answer
without torch.
"""

from __future__ import annotations

import hashlib
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from linkkb.ontology import ModelError, ReasonerError

from linkkb.store import folder as kbfolder
from linkkb.arguments import path_arg
from linkkb.facts.rdf import now

if TYPE_CHECKING:
    from linkkb.knowledge_base import KnowledgeBase


class StaleModelWarning(UserWarning):
    """A stored model was trained on other data than the KB now holds."""


def weights_hash(model_dir: str | Path) -> str:
    """sha256 of a model folder's weights file."""
    from linkkb.reasoners.base import WEIGHTS_FILE

    return hashlib.sha256((Path(model_dir) / WEIGHTS_FILE).read_bytes()).hexdigest()


class ModelCache:
    """The models one KB answers with, by reasoner name."""

    def __init__(self, kb: "KnowledgeBase") -> None:
        self.kb = kb
        self.models: dict[str, Any] = {}
        self.hashes: dict[str, str] = {}
        self.trained_on: dict[str, dict] = {}

    def clear(self) -> None:
        """Forget every cached model (the schema changed)."""
        self.models.clear()

    def train(self, name: str, save: bool | None, **options: Any):
        """Fit ``name`` on the KB's dataset (see :meth:`KnowledgeBase.train`); cached, stored when asked."""
        from linkkb.models.fitting import check_options, fit

        check_options(options.get("seed", 0), options.get("valid"), options.get("holdout", 0.0))
        if options.get("progress") is None:         # the Python default: a bar when someone watches
            options["progress"] = sys.stderr.isatty()
        kb = self.kb
        data = kb.dataset()
        if len(data) == 0:
            raise ReasonerError(f"cannot train {name!r}: the KB holds no observations")
        model, info = fit(name, data, **options)
        self.trained_on[name] = {"reasoner": name, "data_version": kb.data_version, "observations": len(data),
                                 "trained_at": now(), "info": info}
        self.models[name] = model
        self.hashes.pop(name, None)
        if save if save is not None else kb.path is not None:
            if kb.path is None:
                raise ReasonerError("save=True needs an on-disk KB (path=...)")
            kbfolder.save_model(kb.path, model, self.trained_on[name])
        return model

    def use(self, model_dir: str | Path, reasoner: str | None = None):
        """Answer with a saved model folder (refused if trained on another schema, or, with
        ``reasoner``, if it holds another reasoner's model); returns it."""
        from linkkb.reasoners.base import read_model_config
        from linkkb.reasoners.loading import load_model

        held = read_model_config(path_arg(model_dir, "model_dir", ModelError))["reasoner"]
        if reasoner is not None and held != reasoner:
            raise ModelError(f"{model_dir} holds a {held!r} model, not {reasoner!r}; "
                             f"give a {reasoner} model folder or ask with {held}")
        model = load_model(model_dir, schema=self.kb.schema, answer_only=True)   # no torch to answer
        self.models[model.name] = model
        self.hashes[model.name] = weights_hash(model_dir)
        return model

    def status(self, name: str) -> dict | None:
        """The stored model of ``name`` in the KB folder and whether it is stale; None when there is none."""
        kb = self.kb
        if kb.path is None:
            return None
        sm = kbfolder.stored_model(kb.path, name)
        if sm is None:
            return None
        return {"path": sm.path, "observations": sm.observations, "trained_at": sm.trained_at,
                "stale": sm.data_version != kb.data_version, "info": sm.info}

    def load_stored(self, name: str):
        """The model stored in the KB folder (warning when stale), or None."""
        from linkkb.reasoners.loading import load_model

        kb = self.kb
        status = self.status(name)
        if status is None:
            return None
        model = load_model(status["path"], schema=kb.schema, answer_only=True)
        if status["stale"]:
            warnings.warn(StaleModelWarning(
                f"the stored {name} model was trained on {status['observations']} observations at "
                f"{status['trained_at']}; the KB's observations have changed since (now {len(kb)}). "
                f"Retrain it: linkkb train --kb {kb.path} --reasoner {name}"), stacklevel=4)
        self.models[name] = model
        self.trained_on[name] = {"data_version": "" if status["stale"] else kb.data_version,
                                 "observations": status["observations"], "trained_at": status["trained_at"],
                                 "info": status["info"]}
        self.hashes[name] = weights_hash(status["path"])
        return model

    def get(self, name: str):
        """Cached, else stored in the KB folder, else trained now (not stored)."""
        model = self.models.get(name)
        if model is None and self.kb.path is not None:
            model = self.load_stored(name)
        return model if model is not None else self.kb.train(name, save=False)

    def hash(self, model) -> str:
        """The model hash (:func:`linkkb.reasoners.base.model_hash`), cached for the KB's own models."""
        from linkkb.reasoners.base import model_hash

        own = self.models.get(model.name) is model
        h = self.hashes.get(model.name) if own else None
        if h is None:
            h = model_hash(model)
            if own:
                self.hashes[model.name] = h
        return h
