"""The store side of writing observations: one transaction that a signal undoes, the checks that an
import's node IRIs are new, and content-derived IRIs that make importing the same file twice a no-op.
"""

from __future__ import annotations

import hashlib
import json
import sys
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator, Mapping, Sequence

from linkkb.ontology import DataFormatError, Observation, QueryError
from linkkb.ontology import namespaces as ns

from .arguments import mapping_arg
from .interrupts import Cancelled, deferred
from .rdf_io import check_iri
from .store import Store

if TYPE_CHECKING:
    from .knowledge_base import KnowledgeBase

CHUNK = 5000        # IRIs per VALUES block in one query


class ImportResult(int):
    """How many observations an import added (an ``int``), and how many it skipped because the KB
    already held them (``.skipped``)."""

    skipped: int = 0

    def __new__(cls, added: int, skipped: int = 0) -> "ImportResult":
        obj = super().__new__(cls, added)
        obj.skipped = skipped
        return obj


def write_stream(kb: "KnowledgeBase", text: Callable[[], Iterator[str]], nodes: Sequence[str],
                 new_runs: Sequence[str] = ()) -> None:
    """Stream ``text()`` into the store in one transaction, undone under SIGINT / SIGTERM.

    A signal while the store reads aborts the transaction; one that arrives after the last read
    (while it commits) is undone by deleting exactly the nodes written (and ``new_runs``, the run
    nodes that did not exist before). Then :class:`linkkb.interrupts.Cancelled` is raised."""
    kb.mark_data_changed()
    with deferred() as window:
        kb.store.add_nquads(text(), check=window.check)
        if window.arrived() is not None:
            delete_nodes(kb.store, list(nodes) + list(new_runs))
            raise Cancelled(window.signum)
        kb.writes += 1            # still inside the window: a signal after this is after the commit


def exists_any(store: Store, iri: str) -> bool:
    """Whether any graph holds a triple about ``iri``."""
    return bool(store.query(f"ASK {{ GRAPH ?g {{ <{iri}> ?p ?o }} }}"))


def delete_nodes(store: Store, iris: Sequence[str]) -> None:
    """Delete every triple about the given nodes, in every graph."""
    for start in range(0, len(iris), 2000):
        chunk = " ".join(f"<{i}>" for i in iris[start:start + 2000])
        store.update(f"DELETE {{ GRAPH ?g {{ ?s ?p ?o }} }} WHERE {{ VALUES ?s {{ {chunk} }} "
                     f"GRAPH ?g {{ ?s ?p ?o }} }}")


def check_new(store: Store, iris: Sequence[str]) -> None:
    """Raise :class:`DataFormatError` when an IRI repeats or names an observation the store holds."""
    if len(set(iris)) != len(iris):
        raise DataFormatError("the same observation IRI appears twice in one batch")
    for start in range(0, len(iris), CHUNK):
        chunk = " ".join(f"<{i}>" for i in iris[start:start + CHUNK])
        rows = store.query(f"SELECT ?s WHERE {{ GRAPH <{ns.OBSERVED_GRAPH}> {{ ?s a lk:Observation }} "
                           f"VALUES ?s {{ {chunk} }} }} LIMIT 3")
        if rows:
            raise DataFormatError(f"observations already in the KB: {', '.join(str(r['s']) for r in rows)}")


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


def with_content_iris(observations: Sequence[Observation]) -> list[Observation]:
    """Observations with their own IRI, or one made from their content (see ``import_file``)."""
    seen: dict[str, int] = {}
    out = []
    for o in observations:
        if o.iri:
            out.append(o)
            continue
        key = json.dumps([o.object_id, o.instance_id, o.time, sorted(o.pairs)])
        k = seen[key] = seen.get(key, 0) + 1
        digest = hashlib.sha256(f"{key}#{k}".encode()).hexdigest()[:32]
        out.append(Observation(o.pairs, o.object_id, o.instance_id, o.time, o.source, ns.OBS_PREFIX + digest))
    return out


def with_progress(items: Sequence, enabled: bool, desc: str):
    """``items``, under a progress bar on stderr when enabled and long enough to be worth one."""
    if not enabled or len(items) < 2000:
        return items
    from tqdm import tqdm

    return tqdm(items, desc=desc, unit="obs", file=sys.stderr, leave=False)


def changed_observation(kb: "KnowledgeBase", object_id: object, changes: Mapping[str, Any],
                        time: str | None = None, source: str | None = None) -> Observation:
    """An object's current state with some mutable roles changed (see :meth:`KnowledgeBase.observe_change`)."""
    current = kb.observations(object_id, latest=True)
    if not current:
        raise QueryError(f"no observation of object {object_id!r} to change")
    changed = {}
    for role, value in mapping_arg(changes, "observe_change", "a dict of role -> new value(s)", QueryError).items():
        r = kb.schema.role(role)
        if not r.mutable:
            mutable = [x.name for x in kb.schema.roles if x.mutable]
            raise QueryError(f"role {r.name!r} is not mutable (mutable roles: {', '.join(mutable)})")
        changed[r.name] = [value] if isinstance(value, str) else list(value)
    pairs = [(r, v) for r, v in current[0].pairs if r not in changed]
    pairs += [(r, v) for r, vs in changed.items() for v in vs]
    return Observation.make(pairs, object_id, time=time, source=source)
