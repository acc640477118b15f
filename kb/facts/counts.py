"""The counts ``linkkb stats`` shows, kept beside an on-disk store so that reading them is instant.

Counting a big KB with SPARQL scans it (seconds at 100k observations), so the counts are kept in
``linkkb-stats.json`` in the store's folder, tagged with the store's write token
(:meth:`linkkb.store.base.Store.write_token`), which every write to the store changes before it
writes. The file holds while its tag is the token: a write by any path (an update, predictions, a
retraction, another process) makes it stale without having to know about it, and the next
``stats`` counts again and keeps the result. An import or ``observe`` keeps the counts itself:
it adds what it wrote to the counts it started from (:class:`Tally`), so the KB is never scanned
for them. Stores in memory or on another server keep nothing here (others may write them).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from linkkb.ontology import namespaces as ns

FILE = "linkkb-stats.json"


def _file(store: Any) -> "Path | None":
    return Path(store.path) / FILE if store.write_token() is not None else None


def load(store: Any) -> "dict | None":
    """The kept counts when they hold for the store as it is now, else None."""
    path = _file(store)
    if path is None:
        return None
    try:
        kept = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return kept if kept.get("token") == store.write_token() else None


def save(store: Any, counts: dict, token: "str | None") -> None:
    """Keep ``counts`` as made at write token ``token`` (nothing when the store moved on since, or
    the folder cannot be written: the counts are only a shortcut)."""
    path = _file(store)
    if path is None or token is None or token != store.write_token():
        return
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(json.dumps({**counts, "token": token}))
        tmp.replace(path)
    except OSError:
        pass


def as_counts(stats: Any) -> dict:
    """The counts of a :class:`linkkb.facts.reading.KBStats` that this file keeps."""
    return {"observations": stats.observations, "objects": stats.objects, "triples": stats.triples,
            "observed_triples": stats.observed_triples, "predicted_triples": stats.predicted_triples,
            "predictions": stats.predictions, "roles": {r.role: r.observations for r in stats.roles}}


class Tally:
    """What one import or ``observe`` adds to the kept counts: observations, their roles, objects
    not held before, and the lines it wrote (each a new triple: observation nodes are new, and a
    run's lines count only when the run is). Started only when there are counts to add to."""

    def __init__(self, facts: Any, base: dict) -> None:
        self.facts, self.base = facts, base
        self.observations = self.lines = 0
        self.roles: dict[str, int] = {}
        self.objects: set[str] = set()          # objects new to the KB
        self.old_objects: set[str] = set()      # objects it held before
        self.valid = True

    @classmethod
    def start(cls, facts: Any) -> "Tally | None":
        store = facts.store
        if store.write_token() is None:
            return None
        base = load(store)
        if base is None and not store.query("ASK { GRAPH ?g { ?s ?p ?o } }"):      # empty: nothing to count
            base = {"observations": 0, "objects": 0, "triples": 0, "observed_triples": 0, "predicted_triples": 0,
                    "predictions": 0, "roles": {}}
        return cls(facts, base) if base is not None else None

    def chunk(self, objects: list[object]) -> None:
        """Before a chunk of observations is written: its objects the KB held before this write
        (asked of the store, whose readers see it as it was until the write commits)."""
        from linkkb.facts.rdf import object_iri

        fresh = {str(o) for o in objects} - self.objects - self.old_objects
        if fresh and self.base["objects"]:
            iris = {object_iri(o): o for o in fresh}
            rows = self.facts.store.query(f"SELECT ?o WHERE {{ VALUES ?o {{ {' '.join(f'<{i}>' for i in iris)} }} "
                                          f"FILTER EXISTS {{ GRAPH <{ns.OBSERVED_GRAPH}> {{ ?s lk:ofObject ?o }} }} }}")
            self.old_objects.update(iris[str(r["o"])] for r in rows)

    def observation(self, obj: object, ids: list[int], block: str) -> None:
        self.observations += 1
        self.lines += block.count("\n")
        if str(obj) not in self.old_objects:
            self.objects.add(str(obj))
        names = self.facts.schema.roles
        for r in {int(self.facts.schema.value_role[g]) for g in ids}:
            self.roles[names[r].name] = self.roles.get(names[r].name, 0) + 1

    def written(self, line: str) -> None:
        """A line of a new run node."""
        self.lines += line.count("\n")

    def finish(self) -> None:
        """After the write committed: keep the counts it started from plus what it added."""
        if not self.valid:
            return
        store, b = self.facts.store, self.base
        new_objects = len(self.objects)
        roles = dict(b["roles"])
        for name, n in self.roles.items():
            roles[name] = roles.get(name, 0) + n
        save(store, {**b, "observations": b["observations"] + self.observations, "objects": b["objects"] + new_objects,
                     "triples": b["triples"] + self.lines, "observed_triples": b["observed_triples"] + self.lines,
                     "roles": roles}, store.write_token())
