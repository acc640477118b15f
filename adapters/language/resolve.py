"""Resolve a description to the known objects it may mean: "the red cup", "a clean cup", "my mug",
"something to drink from".

Why: a command mostly refers to an object the robot has already seen. The parser grounds the words
in the schema (categories become soft evidence over their values, "not" removes values); the KB's
object memory then ranks its known objects by the probability that each matches now
(:meth:`linkkb.knowledge_base.KnowledgeBase.find`), with the place to look for each.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from linkkb.ontology import Query, Schema

from .parser import parse_command

if TYPE_CHECKING:
    from linkkb.protocol import KnowledgeBaseAPI


def description_query(schema: Schema, text: str) -> Query:
    """``"class=cup color=red"`` as pairs, anything else through the command parser (unknown words
    raise :class:`linkkb.adapters.language.parser.LanguageError` with suggestions)."""
    target = (schema.domain.place_roles or schema.role_names)[-1]     # find ranks objects: unused
    if "=" in text:
        return Query.make(text, target)
    parsed = parse_command(text, schema)
    parsed.targets = parsed.targets or [target]       # a schema without search targets: words only
    query = parsed.query(schema)
    return Query(query.known, (target,))


def resolve(kb: "KnowledgeBaseAPI", text: str, at: object = None, reasoner: str = "cooccur", top_k: int | None = 5) -> list:
    """The known objects ``text`` may refer to, most probable first (:class:`linkkb.memory.objects.Found`)."""
    return kb.find(description_query(kb.schema, text), at=at, reasoner=reasoner, top_k=top_k)
