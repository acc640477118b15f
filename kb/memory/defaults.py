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

from typing import Any

from linkkb.ontology import Query, QueryError

from linkkb.models.cache import ModelCache

CHEAP = ("cooccur", "prior", "random")       # train in well under a second per 100k observations
ENTRY_POINT_GROUP = "linkkb.descriptions"


def untimed_note(object_id: str, n: int) -> str:
    """The one line an answer carries when only untimed observations of the object are known."""
    return (f"object {object_id!r} is known only from {n} untimed observation{'s' if n != 1 else ''}: "
            "an answer from its habits, not from a last sighting")


def memory_reasoner_name(models: ModelCache, name: str | None = None) -> str:
    """The static reasoner object memory uses (the module docstring): ``name`` if given."""
    return name or models.default_name()


def memory_reasoner(models: ModelCache, reasoner: "str | Any | None" = None) -> Any:
    """The static model object memory rests on: ``reasoner`` (a name or a model), else the one the
    module docstring names."""
    if reasoner is not None and not isinstance(reasoner, str):
        return models.resolve(reasoner)
    return models.resolve(memory_reasoner_name(models, reasoner))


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
