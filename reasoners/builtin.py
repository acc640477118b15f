"""linkkb's own reasoners, registered through the ``linkkb.reasoners`` entry point like any plugin.

They are *declared* here from their cards (:mod:`linkkb.reasoners.cards`: name, ``"module:Class"``,
the line ``linkkb reasoners`` shows, the numpy answerer of their stored models), not imported: the
registry imports a reasoner's module the first time that reasoner is used, so ``linkkb ask
--reasoner cooccur`` never imports torch. A module that fails to import (say torch is missing) is
reported as broken when its reasoner is used or listed; the others keep working. Add a built-in
reasoner with a card and one entry in ``cards.STATIC``.
"""

from __future__ import annotations

from . import cards
from .hookspec import hookimpl
from .registry import LazyReasoner


def declare(card: cards.Card) -> LazyReasoner:
    """The registry's lazy declaration of a card's reasoner."""
    return LazyReasoner(card.name, card.target, card.description, answerer=card.answerer)


@hookimpl
def linkkb_reasoners() -> list:
    """The built-in reasoners as lazy declarations (see :class:`linkkb.reasoners.registry.LazyReasoner`)."""
    return [declare(card) for card in cards.STATIC]


@hookimpl
def linkkb_temporal_reasoners() -> list:
    """The built-in temporal reasoners, declared the same way."""
    return [declare(card) for card in cards.TEMPORAL]
