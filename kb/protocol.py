"""What the adapters (perception, language, planner) need of a knowledge base, declared as a Protocol.

The adapters sit above the KB (``ontology <- reasoners <- kb <- adapters <- app``) and use only these
verbs, so the dependency is a checked one (the layers contract sees this module) and anything that
offers them — :class:`linkkb.KnowledgeBase`, or a client of a KB served over HTTP — can stand in.
``tests/test_layers.py`` checks that the KnowledgeBase satisfies it, parameter names included.
"""

from __future__ import annotations

from typing import Any, Mapping, Protocol, Sequence, runtime_checkable

from linkkb.ontology import Distribution, Observation, Query, Schema


@runtime_checkable
class KnowledgeBaseAPI(Protocol):
    """The verbs the adapters call on a knowledge base."""

    @property
    def schema(self) -> Schema:
        """The schema the KB's observations follow (roles, values, the domain's place roles)."""
        ...

    def ask(self, known: Any, target: "str | Sequence[str] | None" = None, reasoner: Any = None,
            top_k: int | None = None, write: bool = False, about: str | None = None, object: object = None,
            at: object = None) -> Distribution:
        """A distribution over a target role (or a joint over several) given known pairs."""
        ...

    def find(self, description: Any, at: object = None, reasoner: Any = None, top_k: int | None = 10) -> Any:
        """Known objects ranked by how well they match a description now, with where to look."""
        ...

    def search(self, query: "Query | Mapping[str, Any]", reasoner: Any = ..., top_k: int | None = 10,
               mode: str = "auto", roles: "Sequence[str] | None" = None) -> Any:
        """Ranked places (the schema's search targets) for a description."""
        ...

    def observe_readings(self, observation: Any, readings: Sequence, run: str | None = None) -> str:
        """Store an observation merged from sensor readings, with their provenance."""
        ...

    def observations(self, object_id: object = None, latest: bool = False) -> list[Observation]:
        """Stored observations, oldest first."""
        ...
