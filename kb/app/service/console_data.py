"""What the console page shows, read from the KB: the object index (one row per known object, for a
paged, filtered list), one object's history, the home's places with the planner's search order, and
the KB's health (data version, stored models and whether they are stale, counts, the sources of its
observations).

The index is built once per data version (``kb.data_version`` changes with every change of the
observed facts), so paging and filtering 10,000 objects costs a slice of a list, not a store query.
"""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass
from typing import Any

@dataclass(frozen=True)
class ObjectRow:
    """One known object as the list shows it: its class, how often and when it was last seen, where."""

    object_id: str
    cls: str
    observations: int
    last_seen: str | None
    place: dict[str, str]         # the last sighting's value of each place role (room, location)
    text: str                     # what the filter words are matched against (lower case)

    def as_dict(self) -> dict[str, Any]:
        return {"object_id": self.object_id, "class": self.cls, "observations": self.observations,
                "last_seen": self.last_seen, "place": self.place}


def _natural(text: str) -> tuple:
    """A sort key that puts ``obj-2`` before ``obj-10``."""
    return tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in re.split(r"(\d+)", text) if p)


class ObjectIndex:
    """The rows of every known object and the sources of the observations, for one data version."""

    def __init__(self) -> None:
        self._version: object = None
        self._lock = threading.Lock()
        self.rows: list[ObjectRow] = []
        self.classes: list[str] = []
        self.sources: list[dict[str, Any]] = []
        self.places: dict[tuple[str, ...], int] = {}      # (room, location) -> observations that saw it there

    def refresh(self, kb: Any, read_lock: Any) -> "ObjectIndex":
        """Rebuild when the KB's data version moved (one read of the observations)."""
        with self._lock:
            if self._version == kb.data_version:
                return self
            with read_lock:
                version = kb.data_version
                observations = kb.observations()
            self._build(observations, tuple(kb.schema.domain.place_roles))
            self._version = version
        return self

    def _build(self, observations: list, place_roles: tuple[str, ...]) -> None:
        latest: dict[str, Any] = {}
        counts: dict[str, int] = {}
        sources: dict[str, list] = {}
        places: dict[tuple[str, ...], int] = {}
        for o in observations:                                  # oldest first: the last one wins
            key = o.object_id if o.object_id is not None else o.instance_id or o.iri
            latest[key] = o
            counts[key] = counts.get(key, 0) + 1
            s = sources.setdefault(o.source or "(none)", [0, None])
            s[0] += 1
            if o.time and (s[1] is None or o.time > s[1]):
                s[1] = o.time
            seen = tuple(o.values(r) for r in place_roles)
            if place_roles and all(len(v) == 1 for v in seen):
                key_place = tuple(v[0] for v in seen)
                places[key_place] = places.get(key_place, 0) + 1
        rows = []
        for key, o in latest.items():
            values = o.as_dict()
            cls = ", ".join(values.get("class", [])) or "?"
            place = {r: ", ".join(values[r]) for r in place_roles if r in values}
            text = " ".join([key, cls, *place.values()]).lower()
            rows.append(ObjectRow(str(key), cls, counts[key], o.time, place, text))
        rows.sort(key=lambda r: _natural(r.object_id))
        self.rows = rows
        self.classes = sorted({r.cls for r in rows})
        self.places = places
        self.sources = sorted(({"source": k, "observations": n, "last_time": t} for k, (n, t) in sources.items()),
                              key=lambda s: s["last_time"] or "", reverse=True)

    def page(self, words: str = "", cls: str | None = None, offset: int = 0, limit: int = 50
             ) -> tuple[int, list[ObjectRow]]:
        """The rows whose id, class or place hold every word (and of class ``cls``), and how many."""
        terms = words.lower().split()
        rows = [r for r in self.rows if (cls is None or r.cls == cls) and all(t in r.text for t in terms)]
        return len(rows), rows[offset:offset + limit]


def history_rows(observations: list) -> list[dict[str, Any]]:
    """One object's observations, oldest first, as the timeline shows them."""
    return [{"time": o.time, "source": o.source, "iri": o.iri, "instance_id": o.instance_id,
             "properties": o.as_dict()} for o in observations]


def model_info(kb: Any, name: str) -> dict[str, Any]:
    """What answers with reasoner ``name``: its registered version and its stored model, if any."""
    from linkkb.reasoners.registry import available

    info = next((i for i in available() if i.name == name), None)
    status = kb.model_status(name) if info is not None else None
    return {"name": name, "version": info.version if info else None, "stored": status is not None,
            "trained_at": (status or {}).get("trained_at"), "observations": (status or {}).get("observations"),
            "stale": (status or {}).get("stale")}


def health(kb: Any, index: ObjectIndex) -> dict[str, Any]:
    """The KB's health: data version, counts, stored models (stale or not), sources of observations."""
    stats = kb.stats()
    models = [model_info(kb, name) for name in kb.stored_models()]
    return {"data_version": kb.data_version, "store": stats.store, "schema": stats.schema,
            "counts": {"observations": stats.observations, "objects": stats.objects, "triples": stats.triples,
                       "predictions": stats.predictions},
            "models": models, "sources": index.sources[:20]}
