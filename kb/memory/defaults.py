"""What every surface of object memory (Python, CLI, HTTP) takes the same way: the static reasoner
it rests on and a description in words.

**The static reasoner.** Object memory needs a static reasoner for the long-run habits. Unless one
is named, every surface uses the KB's default reasoner (:meth:`linkkb.models.cache.ModelCache.default_name`,
the same rule as a plain ``kb.ask``): the most recently trained static model, here or stored in the
KB folder, else ``cooccur``, which trains in a moment. A named reasoner that is neither cached nor
stored is trained where training is allowed (Python, the CLI, which says so); a request over HTTP
refuses it instead (:func:`untrained`), since a long training inside a request outlives its timeout.

**Descriptions.** ``kb.find("a clean cup")`` reads words as the CLI and HTTP do: text with ``=``
is role=value pairs; other text goes to a description reader registered in the ``linkkb.descriptions``
entry-point group (the language adapter registers its parser there), so the KB itself never
imports an adapter.
"""

from __future__ import annotations

import weakref
from typing import Any

from linkkb.ontology import Query, QueryError

from linkkb.models.cache import ModelCache

CHEAP = ("cooccur", "prior", "random")       # train in well under a second per 100k observations
ENTRY_POINT_GROUP = "linkkb.descriptions"
_HANDLES: "weakref.WeakKeyDictionary[ModelCache, dict[str, StaticModel]]" = weakref.WeakKeyDictionary()


def untimed_note(object_id: str, n: int) -> str:
    """The one line an answer carries when only untimed observations of the object are known."""
    return (f"object {object_id!r} is known only from {n} untimed observation{'s' if n != 1 else ''}: "
            "an answer from its habits, not from a last sighting")


def memory_reasoner_name(models: ModelCache, name: str | None = None) -> str:
    """The static reasoner object memory uses (the module docstring): ``name`` if given."""
    return name or models.default_name()


class StaticModel:
    """The static reasoner object memory rests on, loaded only when something must be asked of it.

    ``key`` names the model: ``name:weights-hash`` for a model stored in the KB folder (answers
    about it can be kept there, :mod:`linkkb.memory.kept`), ``name@id`` for one this process made.
    A question answered from kept answers never loads the model (nor torch, for a network)."""

    def __init__(self, models: ModelCache, name: str, key: str, model: Any = None) -> None:
        self.models, self.name, self.key, self.loaded = models, name, key, model    # loaded: None until asked
        self.schema_seen = models.facts.schema

    @property
    def model(self) -> Any:
        """The model, loaded now if it was not: the folder's (current when this handle was made, so
        no staleness check), keyed again if another process stored a new one meanwhile."""
        if self.loaded is None:
            status = self.models.status(self.name)
            if status is None:
                self.loaded = self.models.resolve(self.name)
            else:
                self.loaded = self.models.use(status["path"], self.name)
                digest = self.models.hashes.get(self.name)
                if digest and ":" in self.key:
                    self.key = f"{self.name}:{digest}"
        return self.loaded

    def predict(self, batch: Any) -> Any:
        return self.model.predict(batch)

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("_"):
            raise AttributeError(attr)
        return getattr(self.model, attr)


def static_key(static: Any) -> str:
    """What names a static model for object memory's caches (:class:`StaticModel`)."""
    return getattr(static, "key", None) or f"{getattr(static, 'name', '')}@{id(static)}"


def memory_reasoner(models: ModelCache, reasoner: "str | Any | None" = None) -> Any:
    """The static model object memory rests on: ``reasoner`` (a name or a model), else the one the
    module docstring names; a stored model not yet loaded is a :class:`StaticModel` that loads it
    when asked."""
    if reasoner is not None and not isinstance(reasoner, str):
        return models.resolve(reasoner)
    name = memory_reasoner_name(models, reasoner)
    held = _HANDLES.setdefault(models, {})
    handle = held.get(name)
    if handle is None or handle.schema_seen is not models.facts.schema or \
            (name in models.models and models.models[name] is not handle.loaded):
        handle = held[name] = _handle(models, name)
    return handle


def _handle(models: ModelCache, name: str) -> StaticModel:
    """The handle of ``name``: keyed by the folder's weights when the model answering is the one
    stored there (loaded from it, or trained and stored by this process). A stale stored model is
    loaded at once, for its warning."""
    from linkkb.models.cache import weights_hash

    status = models.status(name)
    current = status is not None and not status["stale"]
    if name in models.models:
        model = models.models[name]
        stored = status is not None and models.trained_on.get(name, {}).get("trained_at") == status["trained_at"]
        key = f"{name}:{weights_hash(status['path'])}" if stored else f"{name}@{id(model)}"  # type: ignore[index]
        return StaticModel(models, name, key, model)
    if not current:
        models.resolve(name)                         # trained now (cached), or stale (and warned about)
        return _handle(models, name)
    return StaticModel(models, name, f"{name}:{weights_hash(status['path'])}")  # type: ignore[index]


def untrained(models: ModelCache, name: str) -> str | None:
    """Why ``name`` cannot answer a request now (neither cached nor stored and not cheap to train),
    with the command that trains it; None when it can."""
    if name in CHEAP or name in models.models:
        return None
    path = models.facts.path
    if path is not None and models.status(name) is not None:
        return None
    where = f"--kb {path}" if path is not None else "--kb DIR"
    return (f"the {name} reasoner is not trained for this KB, and training it inside a request would outlive "
            f"the request; train it first (linkkb train {where} --reasoner {name}, or POST /train), or ask "
            f"with a trained reasoner or one of {', '.join(CHEAP)}")


def description_query(schema: Any, description: Any) -> Query:
    """A description as a query: a :class:`Query`, a mapping or pairs, ``role=value`` text, or
    words read by the registered description reader (the module docstring)."""
    if isinstance(description, Query):
        return description
    target = schema.role_names[0]               # find ranks objects: the target is not used
    if not isinstance(description, str) or "=" in description or not description.strip():
        return Query.make(description, target)
    reader = _reader()
    if reader is None:
        raise QueryError(f"cannot read {description!r}: write the description as role=value pairs "
                         "(class=cup cleanliness=clean), or install the language adapter to read words")
    query = reader(schema, description)
    return Query(query.known, (target,))


def _reader() -> Any:
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        return ep.load()
    return None
