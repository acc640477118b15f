"""The KB's models: reasoners trained here or loaded from ``DIR/models/<name>/``, each with what it
was trained on (so a stored model trained on other data is reported stale) and its weights' hash (the
provenance of every answer written back); and answering with them.

:class:`ModelCache` is the models half of the knowledge base (the facts half is
:class:`linkkb.facts.core.Facts`, which it reads from): the helpers that answer (write-back, object
search, active perception, SPARQL reasoner functions) take one, so none of them climbs back into the
facade.

Stored models load with ``answer_only=True``: the reasoner package then decides whether it can answer
without torch.

**The default reasoner** (:meth:`ModelCache.default_name`), one rule for every surface that answers
without a reasoner named (``kb.ask`` and its joint asks, ``ask_many``, ``infer``, ``search``, object
memory, ``linkkb ask`` / ``infer``, ``linkkb serve``'s requests): the KB's most recently trained
static model, trained (or loaded with ``use``) in this process or stored in the KB folder, whichever
was trained last; with none, ``cooccur``, which trains in a moment. So an answer never waits on a
silent long training, and a plain ``linkkb train`` (``auto``, :data:`TRAIN_DEFAULT`) is what answers
next. A reasoner that is named is trained where it is not cached or stored (Python, the CLI).
"""

from __future__ import annotations

import hashlib
import sys
import warnings
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from linkkb.ontology import Distribution, LinkKBError, ModelError, Query, ReasonerError

from linkkb.store import folder as kbfolder
from linkkb.arguments import path_arg
from linkkb.facts.core import Facts
from linkkb.facts.dataset import read_dataset
from linkkb.facts.rdf import now
from linkkb.facts.reading import count_observations

if TYPE_CHECKING:
    from linkkb.models.answer import Plan


class StaleModelWarning(UserWarning):
    """A stored model was trained on other data than the KB now holds."""


def weights_hash(model_dir: str | Path) -> str:
    """sha256 of a model folder's weights file."""
    from linkkb.reasoners.base import WEIGHTS_FILE

    return hashlib.sha256((Path(model_dir) / WEIGHTS_FILE).read_bytes()).hexdigest()


#: the reasoner that answers when none is named and the KB has no trained model (trains in a moment)
FALLBACK = "cooccur"
#: the reasoner a training trains when none is named: chosen on the KB's own validation objects
TRAIN_DEFAULT = "auto"


def _when(stamp: str) -> datetime:
    try:
        t = datetime.fromisoformat(stamp.replace("Z", "+00:00"))
    except ValueError:
        return datetime.min.replace(tzinfo=timezone.utc)
    return t if t.tzinfo else t.replace(tzinfo=timezone.utc)


def _static(name: str) -> bool:
    from linkkb.reasoners.registry import reasoner_kind

    return reasoner_kind(name) != "temporal"      # unknown or broken: resolving it names the problem


class ModelCache:
    """The models one KB answers with, by reasoner name."""

    def __init__(self, facts: Facts) -> None:
        self.facts = facts
        self.schema = facts.schema          # the schema the cached models were made for
        self.models: dict[str, Any] = {}
        self.hashes: dict[str, str] = {}
        self.trained_on: dict[str, dict] = {}
        self.chosen: dict[str, str] = {}     # name -> when it was trained or loaded with use() here
        self._scan: tuple[list, dict] | None = None   # (stored folders' stamps, when each was trained)

    def clear(self) -> None:
        """Forget every cached model (the schema changed)."""
        self.models.clear()
        self.chosen.clear()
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
        self.chosen[name] = self.trained_on[name]["trained_at"]
        self.hashes.pop(name, None)
        if save if save is not None else facts.path is not None:
            if facts.path is None:
                raise ReasonerError("save=True needs an on-disk KB (path=...)")
            kbfolder.save_model(facts.path, model, self.trained_on[name])
        return model

    def use(self, model_dir: str | Path, reasoner: str | None = None, chosen: bool = False):
        """Answer with a saved model folder (refused if trained on another schema, or, with
        ``reasoner``, if it holds another reasoner's model); returns it. ``chosen``: the user chose
        it (``kb.use``), so it answers by default from now on (:meth:`default_name`); a helper that
        only loads a model leaves the default as it was."""
        from linkkb.reasoners.base import read_model_config
        from linkkb.reasoners.loading import load_model

        held = read_model_config(path_arg(model_dir, "model_dir", ModelError))["reasoner"]
        if reasoner is not None and held != reasoner:
            raise ModelError(f"{model_dir} holds a {held!r} model, not {reasoner!r}; "
                             f"give a {reasoner} model folder or ask with {held}")
        model = load_model(model_dir, schema=self.facts.schema, answer_only=True)   # no torch to answer
        self.models[model.name] = model
        if chosen:
            self.chosen[model.name] = now()
        self.hashes[model.name] = weights_hash(model_dir)
        return model

    def default_name(self) -> str:
        """The reasoner that answers when none is named (the module docstring): the most recently
        trained static model, here or in the KB folder, else :data:`FALLBACK`."""
        self._current()
        when = dict(self._stored_times())
        for order, (name, stamp) in enumerate(self.chosen.items(), start=1):
            if name in self.models:
                when[name] = max(when.get(name, (_when(stamp), 0)), (_when(stamp), order))
        static = [n for n in when if _static(n)]
        return max(static, key=lambda n: when[n]) if static else FALLBACK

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

    def _stored_times(self) -> dict[str, tuple[datetime, int]]:
        """When each model stored in the KB folder was trained; read again only when a model folder
        changed (a save swaps a fresh folder in), so a request pays a ``stat`` per stored model."""
        path = self.facts.path
        root = path / kbfolder.MODELS_DIR if path is not None else None
        if root is None or not root.is_dir():
            return {}
        key = []
        for entry in sorted(root.iterdir()):
            try:
                key.append((entry.name, (entry / kbfolder.TRAINED_ON).stat().st_mtime_ns))
            except OSError:
                continue
        if self._scan is not None and self._scan[0] == key:
            return self._scan[1]
        when: dict[str, tuple[datetime, int]] = {}
        for name in kbfolder.stored_models(path):
            try:
                sm = kbfolder.stored_model(path, name)
            except LinkKBError:           # a corrupt folder answers only when named, with its error
                continue
            if sm is not None:
                when[name] = (_when(sm.trained_at), 0)
        self._scan = (key, when)
        return when

    def resolve(self, reasoner: "str | Any | None") -> Any:
        """The model for a reasoner name (see :meth:`get`), ``None`` (the default, :meth:`default_name`)
        or a reasoner object made for this schema."""
        if reasoner is None:
            reasoner = self.default_name()
        if isinstance(reasoner, str):
            return self.get(reasoner)
        if hasattr(reasoner, "predict") and hasattr(reasoner, "schema"):
            if reasoner.schema != self.facts.schema:
                raise ReasonerError(f"reasoner {reasoner!r} was made for another schema")
            return reasoner
        raise ReasonerError(f"not a reasoner: {reasoner!r}")

    def answer(self, model: Any, queries: Sequence[Query], top_k: int | None = None,
               plans: "Sequence[Plan] | None" = None) -> list[Distribution]:
        """Answer checked queries with a resolved model: soft evidence and the chain rule over the
        targets (:mod:`linkkb.models.answer`), one batched predict call per chain step. ``plans``:
        the queries' plans where checking them made them already."""
        from linkkb.models.answer import answer_queries

        return answer_queries(model, self.facts.schema, queries, top_k, self.facts.value_id, plans)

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
