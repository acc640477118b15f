"""Object memory: object-anchored questions ("where is *this* cup now?") and finding known objects.

Why: a robot mostly deals with objects it has seen before. ``kb.ask(known, target)`` answers for a
novel object described by its properties; this module answers for a *known* object at a time:

- an immutable target role (color, material) comes from the object's own sightings: the share of
  sightings that reported each value; single-valued roles reported with different values are
  listed in ``conflicts``, never silently resolved;
- a mutable target role (location, cleanliness) comes from a temporal reasoner
  (:mod:`linkkb.reasoners.temporal`, default ``persistence``) fitted on the KB's own time-stamped
  histories, over a static reasoner's answer as the long-run distribution.

``find(description, at)`` ranks every known object by the probability that it matches the
description at ``at``: the product over the described pairs of ``P(role = value)`` (immutable roles
from the object's sightings, mutable ones from the temporal reasoner), with the place to look (the
most probable room and location then). The time ``at`` defaults to the KB's clock: the latest
sighting it holds.

The KB hands the reasoners encoded histories (:class:`linkkb.ontology.histories.History`), never RDF.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np

from linkkb.ontology import Distribution, Query, QueryError, suggest
from linkkb.ontology.histories import History, encode_history, format_time, group_by_object, parse_time

_MEMORIES: "weakref.WeakKeyDictionary[Any, ObjectMemory]" = weakref.WeakKeyDictionary()
MAX_FIT = 10000          # transitions the temporal reasoner is fitted on (a seeded sample beyond)
PLACE_ROLES = ("room", "location")


@dataclass(frozen=True)
class ObjectDistribution(Distribution):
    """A :class:`Distribution` about one known object at one time, with what it rests on."""

    object_id: str = ""
    at: str = ""
    last_seen: str = ""
    conflicts: dict = field(default_factory=dict)


@dataclass
class Found:
    """One known object that may match a description: its probability and where to look."""

    object_id: str
    probability: float
    place: dict[str, str]
    place_probability: float
    last_seen: str

    def as_dict(self) -> dict[str, Any]:
        return {"object_id": self.object_id, "probability": self.probability, "place": self.place,
                "place_probability": self.place_probability, "last_seen": self.last_seen}


class ObjectMemory:
    """The histories of a KB's objects and the temporal reasoner fitted on them (one per static
    reasoner). Built from ``kb.observations()``; rebuilt when the KB's data changes."""

    def __init__(self, kb: Any, temporal: str = "persistence") -> None:
        self.kb, self.temporal_name = kb, temporal
        self.schema = kb.schema
        self._size: object = None
        self._models: dict[int, Any] = {}
        self._long: dict = {}
        self._rows: dict = {}
        self._blocks = {}

    # ---- histories ----------------------------------------------------------------------------
    def refresh(self) -> None:
        """Re-read the histories if the KB changed since they were read (its ``data_version``)."""
        n = self.kb.data_version
        if n == self._size:
            return
        groups = group_by_object(self.kb.observations())
        names: dict = {}
        self.histories: dict[str, History] = {o: encode_history(self.schema, obs, o, names)
                                              for o, obs in groups.items()}
        self.histories = {o: h for o, h in self.histories.items() if len(h)}
        self.clock = max((float(h.times[-1]) for h in self.histories.values()), default=0.0)
        self._ids = list(self.histories)
        self._first = np.array([float(self.histories[o].times[0]) for o in self._ids])
        self._last = np.array([float(self.histories[o].times[-1]) for o in self._ids])
        self._blocks: dict = {}
        self._fixed = np.stack([self._immutable_all(self.histories[o]) for o in self._ids]) \
            if self._ids else np.zeros((0, self.schema.n_values))
        self._size, self._models, self._long, self._rows = n, {}, {}, {}

    def history(self, object_id: object) -> History:
        """The history of one object; an unknown id raises with the nearest known ids."""
        self.refresh()
        oid = str(object_id)
        if oid not in self.histories:
            near = suggest(oid, list(self.histories))
            hint = f"; did you mean {' or '.join(repr(n) for n in near)}?" if near else ""
            raise QueryError(f"no time-stamped observations of object {oid!r} in this KB{hint}")
        return self.histories[oid]

    def time(self, at: object, history: History | None = None) -> float:
        """``at`` in seconds (default: the KB's clock); before the object's first sighting is an error."""
        t = self.clock if at is None else parse_time(at)  # type: ignore[arg-type]
        if history is not None and t < float(history.times[0]):
            raise QueryError(f"{format_time(t)} is before the first sighting of object {history.object_id!r} "
                             f"({format_time(float(history.times[0]))}): nothing is known about it then")
        return t

    # ---- the temporal reasoner -----------------------------------------------------------------
    def model(self, static: Any) -> Any:
        """The temporal reasoner fitted over ``static`` (cached per static model)."""
        from linkkb.reasoners.registry import get_reasoner
        from linkkb.reasoners.temporal import training_cursors, transitions

        key = id(static)
        if key not in self._models:
            cursors = training_cursors(list(self.histories.values()), limit=MAX_FIT)
            temporal = get_reasoner(self.temporal_name)(self.schema)
            self._models[key] = (static, temporal.fit_transitions(
                transitions(self.schema, cursors, static, self._long)))
        return self._models[key][1]

    # ---- the facade's entry points ----------------------------------------------------------------
    def ask_query(self, known: Any, target: Any, object_id: object, at: object, static: Any) -> ObjectDistribution:
        """``kb.ask(known, target, object=ID, at=TIME)``: hard known pairs are current evidence."""
        query = known if isinstance(known, Query) else Query.make(known or {}, target if target is not None else ())
        if len(query.targets) != 1:
            raise QueryError("an object-anchored question has one target role")
        if not query.hard:
            raise QueryError("an object-anchored question takes hard known pairs (role=value) only")
        pairs = [self.schema.canonical(r, v) for r, v in query.known]  # type: ignore[arg-type]
        return self.ask(object_id, query.target, static, at, pairs)

    def find_query(self, description: Any, static: Any, at: object, top_k: int | None) -> list[Found]:
        """``kb.find(description, at)``: the description as known pairs (soft values allowed)."""
        query = description if isinstance(description, Query) else Query.make(description, "location")
        for r, v in query.known:
            for name in ([v] if isinstance(v, str) else [x for x, _ in v]):
                self.schema.value_id(r, name)                    # unknown names raise with suggestions
        return self.find(query, static, at, top_k)

    # ---- asking about one object ------------------------------------------------------------------
    def ask(self, object_id: object, target: str, static: Any, at: object = None,
            known: Sequence[tuple[str, str]] = ()) -> ObjectDistribution:
        """The distribution of ``target`` for the known object at ``at`` (see the module docstring)."""
        h = self.history(object_id)
        t = self.time(at, h)
        seen = h.upto(t)
        rid = self.schema.role_id(target)
        role = self.schema.roles[rid]
        last = format_time(float(seen.times[-1]))
        if rid in h.roles:
            probs = self._mutable(seen, [h.roles.index(rid)], t, static, known)[0]
        else:
            if role.mutable:
                raise QueryError(f"{role.name!r} is multi-valued and mutable: object-anchored answers "
                                 "cover single-valued mutable roles and the immutable ones")
            probs = self._immutable(seen, rid)
        sl = self.schema.role_slice(rid)
        return _object_dist(role.name, list(role.values), probs[sl], self._models, static, h.object_id,
                            format_time(t), last, {r: list(v) for r, v in h.conflicts.items()})

    def _immutable_all(self, h: History) -> np.ndarray:
        """(V,) for every immutable value: 1 if reported (a single-valued role reported with k
        different values: 1/k each), 1/K for a role never reported."""
        out = np.zeros(self.schema.n_values)
        for rid, role in enumerate(self.schema.roles):
            if not role.mutable:
                out += self._immutable(h, rid) * (1 if not role.multi_valued else 0)
                if role.multi_valued:
                    sl = self.schema.role_slice(rid)
                    vals = [self.schema.value_id(r, v) for r, v in h.fixed if r == role.name]
                    out[sl] = 1.0 / (sl.stop - sl.start) if not vals else 0.0
                    out[vals] = 1.0
        return out

    def _immutable(self, h: History, rid: int) -> np.ndarray:
        """Share of the object's sightings that reported each value of an immutable role (uniform
        if never reported): conflicting reports keep their weights."""
        out = np.zeros(self.schema.n_values)
        name = self.schema.roles[rid].name
        for r, v in h.fixed:
            if r == name:
                out[self.schema.value_id(r, v)] = (h.counts or {}).get((r, v), 1)
        if not out.any():
            out[self.schema.role_slice(rid)] = 1.0
        return out / out.sum()

    def _mutable(self, h: History, columns: Sequence[int], t: float, static: Any,
                 known: Sequence[tuple[str, str]] = ()) -> np.ndarray:
        """(len(columns), V): the temporal reasoner's predictive of tracked columns at ``t``."""
        from linkkb.reasoners.temporal import Cursor, transitions

        if known:
            ids = {self.schema.value_id(r, v) for r, v in known}
            h = replace(h, fixed=tuple(h.fixed) + tuple(known), evidence=tuple(sorted(set(h.evidence) | ids)))
        model = self.model(static)
        cursors = [Cursor(h, t, j) for j in columns]
        data = (transitions(self.schema, cursors, static, self._long) if known
                else self._transitions(cursors, static))
        return model.predict_transitions(data)

    def _transitions(self, cursors: Sequence[Any], static: Any) -> Any:
        """:func:`transitions` with the static answers cached per (object, sightings, role): only the
        gaps depend on the time asked, so a repeated question costs no static predict call."""
        from linkkb.reasoners.temporal import Transitions, transitions

        keys = [(c.history.object_id, len(c.history), c.column, id(static)) for c in cursors]
        miss = [i for i, k in enumerate(keys) if k not in self._rows]
        if miss:
            new = transitions(self.schema, [cursors[i] for i in miss], static, self._long)
            for j, i in enumerate(miss):
                gap_shift = cursors[i].at
                self._rows[keys[i]] = (new.cls[j], new.role[j], gap_shift - new.gap_role[j],
                                       gap_shift - new.gap_seen[j], new.last[j], new.same[j], new.long[j],
                                       new.own[j])
        rows = [self._rows[k] for k in keys]
        at = np.array([c.at for c in cursors])
        return Transitions(np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                           at - np.array([r[2] for r in rows]), at - np.array([r[3] for r in rows]),
                           np.array([r[4] for r in rows]), np.stack([r[5] for r in rows]),
                           np.stack([r[6] for r in rows]), np.full(len(rows), -1, np.int64),
                           np.stack([r[7] for r in rows]))

    # ---- finding among known objects ----------------------------------------------------------------
    def find(self, query: Query, static: Any, at: object = None, top_k: int | None = 10) -> list[Found]:
        """Known objects ranked by ``P(matches the description at at)``, with the place to look."""
        self.refresh()
        t = self.time(at)
        s = self.schema
        if not self._ids:
            return []
        model = self.model(static)
        roles = self.histories[self._ids[0]].roles
        wanted = [(s.role_id(r), v) for r, v in query.known]
        cols = sorted({roles.index(r) for r, _ in wanted if r in roles}
                      | {roles.index(s.role_id(p)) for p in PLACE_ROLES if p in s.role_names})
        known = np.flatnonzero(self._first <= t)
        if not len(known):
            return []
        probs = self._predict_block(known, cols, t, static, model)
        score = np.ones(len(known))
        for rid, v in wanted:
            score *= self._match(probs, roles, cols, rid, v, self._fixed[known])
        k = min(top_k or len(known), len(known))
        top = np.argpartition(-score, k - 1)[:k] if k < len(known) else np.arange(len(known))
        top = top[np.lexsort((top, -score[top]))]
        return [self._found(self._ids[known[i]], probs[i], cols, float(score[i])) for i in top if score[i] > 0]

    def _predict_block(self, known: np.ndarray, cols: list[int], t: float, static: Any, model: Any) -> np.ndarray:
        """(len(known), len(cols), V): every known object's predictive of each column at ``t``.

        The static answers of each object's full history are encoded once per (columns, static
        reasoner) and kept as one block of arrays; asking at another time only changes the gaps.
        Objects seen again after ``t`` (a question about the past) take the per-object path."""
        from dataclasses import replace

        from linkkb.reasoners.temporal import Cursor, Transitions

        key = (tuple(cols), id(static))
        if key not in self._blocks:
            cursors = [Cursor(self.histories[o], float(self.histories[o].times[-1]), j)
                       for o in self._ids for j in cols]
            data = self._transitions(cursors, static)
            if hasattr(model, "habits"):
                data = replace(model.habits(data), own=None)
            at = np.array([c.at for c in cursors])
            self._blocks[key] = (data, at - data.gap_role, at - data.gap_seen)
        data, t_role, t_seen = self._blocks[key]
        rows = (known[:, None] * len(cols) + np.arange(len(cols))[None]).ravel()
        pick = Transitions(data.cls[rows], data.role[rows], t - t_role[rows], t - t_seen[rows], data.last[rows],
                           data.same[rows], data.long[rows], data.target[rows],
                           None if data.own is None else data.own[rows])
        probs = model.predict_transitions(pick).reshape(len(known), len(cols), -1)
        past = np.flatnonzero(self._last[known] > t)
        for i in past:
            h = self.histories[self._ids[known[i]]].upto(t)
            probs[i] = model.predict_transitions(self._transitions([Cursor(h, t, j) for j in cols], static))
        return probs

    def _match(self, probs: np.ndarray, roles: tuple[int, ...], cols: list[int], rid: int, value: Any,
               fixed: np.ndarray) -> np.ndarray:
        """(n,) ``P(role rid matches value)`` for each object; a soft value sums its weights."""
        s = self.schema
        options = [(value, 1.0)] if isinstance(value, str) else list(value)
        out = np.zeros(len(probs))
        for name, w in options:
            vid = s.value_id(rid, name)
            if rid in roles:
                out += w * probs[:, cols.index(roles.index(rid)), vid]
            else:
                out += w * fixed[:, vid]
        return out

    def _found(self, oid: str, probs: np.ndarray, cols: list[int], p: float) -> Found:
        s, h = self.schema, self.histories[oid]
        place, pp = {}, 1.0
        for name in PLACE_ROLES:
            if name in s.role_names:
                row = probs[cols.index(h.roles.index(s.role_id(name)))]
                vid = int(np.argmax(row))
                place[name] = s.value_name(vid)[1]
                pp *= float(row[vid])
        return Found(oid, p, place, pp, format_time(float(h.times[-1])))


def _object_dist(role: str, values: list, probs: np.ndarray, models: dict, static: Any, oid: str,
                 at: str, last: str, conflicts: dict) -> ObjectDistribution:
    base = Distribution.from_scores((role,), values, probs, "")
    name = getattr(static, "name", "")
    temporal = next((m.name for st, m in models.values() if st is static), "")
    who = f"{temporal}+{name}" if temporal else "observed"
    return ObjectDistribution(base.roles, base.values, base.probs, who, oid, at, last, conflicts)


def memory_of(kb: Any) -> ObjectMemory:
    """The object memory of a KB (one per KB object, made on first use, gone with the KB)."""
    if kb not in _MEMORIES:
        _MEMORIES[kb] = ObjectMemory(kb)
    return _MEMORIES[kb]
