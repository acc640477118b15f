"""The KB's models: reasoners trained here or loaded from ``DIR/models/<name>/``, each with what it
was trained on (so a stored model trained on other data is reported stale) and its weights' hash (the
provenance of every answer written back); and answering with them.

:class:`ModelCache` is the models half of the knowledge base (the facts half is
:class:`linkkb.facts.core.Facts`, which it reads from): the helpers that answer (write-back, object
search, active perception, SPARQL reasoner functions) take one, so none of them climbs back into the
facade.

Stored models load with ``answer_only=True``: the reasoner package then decides whether it can answer
without torch.
"""

from __future__ import annotations

import hashlib
import sys
import warnings
from pathlib import Path
from typing import Any, Sequence

from linkkb.ontology import Distribution, ModelError, Query, ReasonerError

from linkkb.store import folder as kbfolder
from linkkb.arguments import path_arg
from linkkb.facts.core import Facts
from linkkb.facts.dataset import read_dataset
from linkkb.facts.rdf import now
from linkkb.facts.reading import count_observations


class StaleModelWarning(UserWarning):
    """A stored model was trained on other data than the KB now holds."""


def weights_hash(model_dir: str | Path) -> str:
    """sha256 of a model folder's weights file."""
    from linkkb.reasoners.base import WEIGHTS_FILE

    return hashlib.sha256((Path(model_dir) / WEIGHTS_FILE).read_bytes()).hexdigest()


class ModelCache:
    """The models one KB answers with, by reasoner name."""

    def __init__(self, facts: Facts) -> None:
        self.facts = facts
        self.schema = facts.schema          # the schema the cached models were made for
        self.models: dict[str, Any] = {}
        self.hashes: dict[str, str] = {}
        self.trained_on: dict[str, dict] = {}

    def clear(self) -> None:
        """Forget every cached model (the schema changed)."""
        self.models.clear()
        self.schema = self.facts.schema

    def _current(self) -> None:
        if self.schema is not self.facts.schema:     # an import adopted an inferred schema
            self.clear()

    def train(self, name: str, save: bool | None, **options: Any):
        """Fit ``name`` on the KB's dataset (see :meth:`KnowledgeBase.train`); cached, stored when asked."""
        from linkkb.models.fitting import check_options, fit

        check_options(options.get("seed", 0), options.get("valid"), options.get("holdout", 0.0))
        if options.get("progress") is None:         # the Python default: a bar when someone watches
            options["progress"] = sys.stderr.isatty()
        self._current()
        facts = self.facts
        data = read_dataset(facts)
        if len(data) == 0:
            raise ReasonerError(f"cannot train {name!r}: the KB holds no observations")
        model, info = fit(name, data, **options)
        self.trained_on[name] = {"reasoner": name, "data_version": facts.data_version, "observations": len(data),
                                 "trained_at": now(), "info": info}
        self.models[name] = model
        self.hashes.pop(name, None)
        if save if save is not None else facts.path is not None:
            if facts.path is None:
                raise ReasonerError("save=True needs an on-disk KB (path=...)")
            kbfolder.save_model(facts.path, model, self.trained_on[name])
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
        model = load_model(model_dir, schema=self.facts.schema, answer_only=True)   # no torch to answer
        self.models[model.name] = model
        self.hashes[model.name] = weights_hash(model_dir)
        return model

    def status(self, name: str) -> dict | None:
        """The stored model of ``name`` in the KB folder and whether it is stale; None when there is none."""
        facts = self.facts
        if facts.path is None:
            return None
        sm = kbfolder.stored_model(facts.path, name)
        if sm is None:
            return None
        return {"path": sm.path, "observations": sm.observations, "trained_at": sm.trained_at,
                "stale": sm.data_version != facts.data_version, "info": sm.info}

    def load_stored(self, name: str):
        """The model stored in the KB folder (warning when stale), or None."""
        from linkkb.reasoners.loading import load_model

        facts = self.facts
        status = self.status(name)
        if status is None:
            return None
        model = load_model(status["path"], schema=facts.schema, answer_only=True)
        if status["stale"]:
            warnings.warn(StaleModelWarning(
                f"the stored {name} model was trained on {status['observations']} observations at "
                f"{status['trained_at']}; the KB's observations have changed since (now {count_observations(facts)}). "
                f"Retrain it: linkkb train --kb {facts.path} --reasoner {name}"), stacklevel=4)
        self.models[name] = model
        self.trained_on[name] = {"data_version": "" if status["stale"] else facts.data_version,
                                 "observations": status["observations"], "trained_at": status["trained_at"],
                                 "info": status["info"]}
        self.hashes[name] = weights_hash(status["path"])
        return model

    def ready(self, name: str) -> bool:
        """Whether ``name`` answers now from memory: no load from the folder and no training first."""
        return self.schema is self.facts.schema and name in self.models

    def get(self, name: str):
        """Cached, else stored in the KB folder, else trained now (not stored)."""
        self._current()
        model = self.models.get(name)
        if model is None and self.facts.path is not None:
            model = self.load_stored(name)
        return model if model is not None else self.train(name, save=False)

    def resolve(self, reasoner: "str | Any") -> Any:
        """The model for a reasoner name (see :meth:`get`) or a reasoner object made for this schema."""
        if isinstance(reasoner, str):
            return self.get(reasoner)
        if hasattr(reasoner, "predict") and hasattr(reasoner, "schema"):
            if reasoner.schema != self.facts.schema:
                raise ReasonerError(f"reasoner {reasoner!r} was made for another schema")
            return reasoner
        raise ReasonerError(f"not a reasoner: {reasoner!r}")

    def answer(self, model: Any, queries: Sequence[Query], top_k: int | None = None) -> list[Distribution]:
        """Answer checked queries with a resolved model: soft evidence and the chain rule over the
        targets (:mod:`linkkb.models.answer`), one batched predict call per chain step."""
        from linkkb.models.answer import answer_queries

        return answer_queries(model, self.facts.schema, queries, top_k, self.facts.value_id)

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
