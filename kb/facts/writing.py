"""The store side of writing observations: the checks that node IRIs are new or held, the undo of
written nodes, and the observation that an object's change makes. (Writing itself: :mod:`linkkb.io.ingest`.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

from linkkb.ontology import Observation, QueryError
from linkkb.ontology import namespaces as ns

from linkkb.arguments import mapping_arg
from linkkb.facts.rdf import check_iri
from linkkb.facts.reading import observations
from linkkb.store.base import Store

if TYPE_CHECKING:
    from linkkb.facts.core import Facts

CHUNK = 5000        # IRIs per VALUES block in one query


class ImportResult(int):
    """How many observations an import added (an ``int``), and how many it skipped because the KB
    already held them (``.skipped``)."""

    skipped: int = 0

    def __new__(cls, added: int, skipped: int = 0) -> "ImportResult":
        obj = super().__new__(cls, added)
        obj.skipped = skipped
        return obj


def exists_any(store: Store, iri: str) -> bool:
    """Whether any graph holds a triple about ``iri``."""
    return bool(store.query(f"ASK {{ GRAPH ?g {{ <{iri}> ?p ?o }} }}"))


def delete_nodes(store: Store, iris: Sequence[str]) -> None:
    """Delete every triple about the given nodes, in every graph."""
    for start in range(0, len(iris), 2000):
        chunk = " ".join(f"<{i}>" for i in iris[start:start + 2000])
        store.update(f"DELETE {{ GRAPH ?g {{ ?s ?p ?o }} }} WHERE {{ VALUES ?s {{ {chunk} }} "
                     f"GRAPH ?g {{ ?s ?p ?o }} }}")


def held(store: Store, iris: Iterable[str]) -> set[str]:
    """Which of ``iris`` are observations in the store."""
    iris = [check_iri(i) for i in iris]
    found: set[str] = set()
    for start in range(0, len(iris), CHUNK):
        chunk = " ".join(f"<{i}>" for i in iris[start:start + CHUNK])
        rows = store.query(f"SELECT ?s WHERE {{ VALUES ?s {{ {chunk} }} GRAPH <{ns.OBSERVED_GRAPH}> "
                           f"{{ ?s a lk:Observation }} }}")
        found.update(str(r["s"]) for r in rows)
    return found


def changed_observation(facts: "Facts", object_id: object, changes: Mapping[str, Any],
                        time: str | None = None, source: str | None = None) -> Observation:
    """An object's current state with some mutable roles changed (see :meth:`KnowledgeBase.observe_change`)."""
    current = observations(facts, object_id, latest=True)
    if not current:
        raise QueryError(f"no observation of object {object_id!r} to change")
    changed = {}
    for role, value in mapping_arg(changes, "observe_change", "a dict of role -> new value(s)", QueryError).items():
        r = facts.schema.role(role)
        if not r.mutable:
            mutable = [x.name for x in facts.schema.roles if x.mutable]
            raise QueryError(f"role {r.name!r} is not mutable (mutable roles: {', '.join(mutable)})")
        changed[r.name] = [value] if isinstance(value, str) else list(value)
    pairs = [(r, v) for r, v in current[0].pairs if r not in changed]
    pairs += [(r, v) for r, vs in changed.items() for v in vs]
    return Observation.make(pairs, object_id, time=time, source=source)
