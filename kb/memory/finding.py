"""``kb.find(description, at)``: which known objects fit a description, most probable first, and
where to look for each.

Each known object is scored by the product over the described pairs of ``P(role = value at at)``
(a category such as "something to drink from" sums over its values; immutable roles from the
object's observations, mutable ones from the temporal reasoner). The order is total, so the first k
of a longer answer are the answer for k: by probability, then by the latest sighting at or before
``at`` (the object the robot dealt with last, when nothing else tells "my mug" from the other
cups; ``why`` then says so), then by object id. The place to look is the most probable joint place
(:mod:`linkkb.memory.places`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from linkkb.ontology import Query
from linkkb.ontology.histories import format_time, tracked_roles

from . import kept, places
from .defaults import description_query, static_key, untimed_note

TIE = 1e-9          # probabilities closer than this (relative) are a tie


@dataclass
class Found:
    """One known object that may match a description: its probability and where to look."""

    object_id: str
    probability: float
    place: dict[str, str]
    place_probability: float
    last_seen: str | None
    untimed: bool = False
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"object_id": self.object_id, "probability": self.probability, "place": self.place,
                "place_probability": self.place_probability, "last_seen": self.last_seen,
                "untimed": self.untimed, "note": self.note}


def id_key(oid: str) -> tuple:
    """Object ids in natural order (``2`` before ``10``)."""
    return (0, int(oid), "") if oid.isdigit() else (1, 0, oid)


class Finder:
    """The find half of :class:`linkkb.memory.objects.ObjectMemory` (it reads the memory's arrays)."""

    def find_query(self, description: Any, static: Any, at: object, top_k: int | None) -> list[Found]:
        """``kb.find(description, at)``: the description as pairs (soft values allowed) or words."""
        s = self.schema
        query = description_query(s, description)
        for r, v in query.known:
            for name in ([v] if isinstance(v, str) else [x for x, _ in v]):
                s.value_id(r, name)                             # unknown names raise with suggestions
        return self.find(query, static, at, top_k)

    def find(self, query: Query, static: Any, at: object = None, top_k: int | None = 10) -> list[Found]:
        """Known objects ranked by ``P(matches the description at at)`` (the module docstring)."""
        self.refresh()
        t = self.time(at)
        s = self.schema
        if not self.ids:
            return []
        model = self.model(static)
        roles = tuple(tracked_roles(s))
        wanted = [(s.role_id(r), v) for r, v in query.known]
        cols = sorted({roles.index(r) for r, _ in wanted if r in roles}
                      | {roles.index(p) for p in places.place_roles(s) if p in roles})
        known = np.flatnonzero(self.first <= t) if not math.isnan(t) else np.arange(len(self.ids))
        if not len(known):
            return []
        score = np.ones(len(known))
        fixed = self.fixed[known]
        for rid, v in wanted:                              # the immutable pairs first: who can match at all
            if rid not in roles:
                score *= self.match(None, roles, cols, rid, v, fixed)
        known, score = known[score > 0], score[score > 0]
        if not len(known):
            return []
        probs = self.predict_block(known, cols, t, static, model)
        for rid, v in wanted:
            if rid in roles:
                score *= self.match(probs, roles, cols, rid, v, None)
        recent = self.latest_at(known, t)
        with np.errstate(divide="ignore"):
            rank = np.round(np.log(score) / TIE) * TIE            # equal up to a relative TIE: a tie
        order = np.lexsort((self.id_order()[known], -recent, -rank))
        order = [int(i) for i in order if score[i] > 0][:top_k or None]
        out = [self.found(self.ids[known[i]], probs[i], cols, float(score[i]), recent[i]) for i in order]
        return explain_ties(out)

    def id_order(self) -> np.ndarray:
        """(objects,) each object's place in natural id order (``2`` before ``10``)."""
        if getattr(self, "_id_order", None) is None or len(self._id_order) != len(self.ids):
            ranks = np.empty(len(self.ids), np.int64)
            ranks[sorted(range(len(self.ids)), key=lambda i: id_key(self.ids[i]))] = np.arange(len(self.ids))
            self._id_order = ranks
        return self._id_order

    def latest_at(self, known: np.ndarray, t: float) -> np.ndarray:
        """(n,) each object's latest sighting at or before ``t`` (-inf: none)."""
        if math.isnan(t):
            return np.full(len(known), -np.inf)
        out = self.last[known].copy()
        for k in np.flatnonzero(out > t):                    # seen again after t: its latest before
            h = self.histories[self.ids[known[k]]]
            j = int(np.searchsorted(h.times, t, side="right"))
            out[k] = float(h.times[j - 1]) if j else -np.inf
        return out

    def predict_block(self, known: np.ndarray, cols: list[int], t: float, static: Any, model: Any) -> np.ndarray:
        """(len(known), len(cols), V): every known object's predictive of each column at ``t``.

        The static answers about each object's latest sighting are kept (:mod:`linkkb.memory.kept`)
        and, per (columns, static reasoner), held as one block with the object's habits applied;
        asking at another time only changes the gaps. Objects seen again after ``t`` (a question
        about the past) take the per-object path."""
        from linkkb.reasoners.temporal import Cursor, Transitions

        key = (tuple(cols), static_key(static))
        if key not in self.blocks:
            answers = self.kept_answers(static)
            data = kept.transitions_of(self.schema, answers, np.arange(len(self.ids)), cols, 0.0)
            if hasattr(model, "habits"):
                data = replace(model.habits(data), own=None)
            self.blocks[key] = (data, -data.gap_role, -data.gap_seen)
        data, t_role, t_seen = self.blocks[key]
        at = 0.0 if math.isnan(t) else t
        rows = (known[:, None] * len(cols) + np.arange(len(cols))[None]).ravel()
        pick = Transitions(data.cls[rows], data.role[rows], at - t_role[rows], at - t_seen[rows], data.last[rows],
                           data.same[rows], data.long[rows], data.target[rows],
                           None if data.own is None else data.own[rows])
        probs = model.predict_transitions(pick).reshape(len(known), len(cols), -1)
        for i in np.flatnonzero(self.last[known] > t):
            h = self.histories[self.ids[known[i]]].upto(t)
            probs[i] = model.predict_transitions(self.transitions([Cursor(h, t, j) for j in cols], static))
        return probs

    def match(self, probs: "np.ndarray | None", roles: tuple[int, ...], cols: list[int], rid: int, value: Any,
              fixed: "np.ndarray | None") -> np.ndarray:
        """(n,) ``P(role rid matches value)`` for each object (a tracked role from ``probs``, an
        immutable one from ``fixed``); a soft value sums its weights."""
        s = self.schema
        options = [(value, 1.0)] if isinstance(value, str) else list(value)
        out = np.zeros(len(probs if probs is not None else fixed))  # type: ignore[arg-type]
        for name, w in options:
            vid = s.value_id(rid, name)
            if rid in roles:
                out += w * probs[:, cols.index(roles.index(rid)), vid]
            else:
                out += w * fixed[:, vid]
        return out

    def found(self, oid: str, probs: np.ndarray, cols: list[int], p: float, recent: float) -> Found:
        s, h = self.schema, self.histories[oid]
        tables = {r: probs[cols.index(h.roles.index(r))][s.role_slice(r)]
                  for r in places.place_roles(s) if r in h.roles}
        place, pp = places.best_place(s, h, tables, self.joint) if tables else ({}, 1.0)
        untimed = not math.isfinite(recent)
        return Found(oid, p, place, pp, None if untimed else format_time(recent), untimed,
                     untimed_note(oid, h.n_untimed) if untimed else "")


def explain_ties(found: list[Found]) -> list[Found]:
    """A note on each object that ranks above another one with the same probability: why it comes
    first (seen more recently, or the same and then by id)."""
    for a, b in zip(found, found[1:]):
        if abs(a.probability - b.probability) <= TIE * max(a.probability, 1e-300) and not a.note:
            how = ("seen more recently: the one the robot dealt with last" if a.last_seen != b.last_seen
                   else "seen at the same time: by object id")
            a.note = f"as probable as object {b.object_id!r}; first because {how}"
    return found
