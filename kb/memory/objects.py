"""Object memory: object-anchored questions ("where is *this* cup now?") and finding known objects.

Why: a robot mostly deals with objects it has seen before. ``kb.ask(known, target)`` answers for a
novel object described by its properties; this module answers for a *known* object at a time:

- an immutable target role (color, material) comes from the object's own observations: the share
  that reported each value; single-valued roles reported with different values are listed in
  ``conflicts``, never silently resolved;
- a mutable target role (location, cleanliness) comes from a temporal reasoner
  (:mod:`linkkb.reasoners.temporal`, default ``persistence``) fitted on the KB's own time-stamped
  histories, over a static reasoner's answer as the long-run distribution;
- several place roles asked together (room and location) are one joint place
  (:mod:`linkkb.memory.places`).

Untimed observations (no ``prov:generatedAtTime``) are sightings at some unknown moment before they
were recorded: they inform an object's habits, never its last sighting. An object known only from
untimed observations is answered from its habits, and the answer says so (``untimed``, ``note``).

``find`` (:mod:`linkkb.memory.finding`) ranks every known object by the probability that it matches
a description at ``at``. The time ``at`` defaults to the KB's clock: the latest sighting it holds.
The observations come from :mod:`linkkb.facts.observed` (arrays kept in the KB folder); the fitted
temporal reasoner from :mod:`linkkb.memory.temporal_store`. The KB hands the reasoners encoded
histories (:class:`linkkb.ontology.histories.History`), never RDF.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np

from linkkb.ontology import Distribution, Query, QueryError, suggest
from linkkb.ontology.histories import History, format_time, parse_time

from linkkb.facts import observed as state

from . import kept, places, summary, temporal_store
from .defaults import memory_reasoner, static_key, untimed_note
from .finding import Finder

__all__ = ["ObjectDistribution", "ObjectMemory", "memory_of", "memory_reasoner", "observed_more"]

_MEMORIES: "weakref.WeakKeyDictionary[Any, ObjectMemory]" = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class ObjectDistribution(Distribution):
    """A :class:`Distribution` about one known object at one time, with what it rests on:
    ``last_seen`` (the latest sighting at or before ``at``; None when there is none), ``untimed``
    (no sighting with a time at or before ``at``: the answer is the object's habits) and ``note``."""

    object_id: str = ""
    at: str | None = None
    last_seen: str | None = None
    conflicts: dict = field(default_factory=dict)
    untimed: bool = False
    note: str = ""

    def as_dict(self) -> dict:
        return {**super().as_dict(), "object_id": self.object_id, "at": self.at, "last_seen": self.last_seen,
                "conflicts": self.conflicts, "untimed": self.untimed, "note": self.note}


class ObjectMemory(Finder):
    """The histories of a KB's objects and the temporal reasoner fitted on them (one per static
    reasoner). Read again when the KB's ``data_version`` changes; extended in place by ``observe``."""

    def __init__(self, facts: Any, temporal: str = "persistence") -> None:
        self.facts, self.temporal_name = facts, temporal
        self.schema = facts.schema
        self.version: object = None
        self.observed = state.empty()
        self.models: dict[str, Any] = {}
        self.long_cache: dict = {}
        self.rows: dict = {}
        self.blocks: dict = {}
        self.answers: dict[str, tuple[Any, kept.Answers]] = {}

    # ---- histories ----------------------------------------------------------------------------
    def refresh(self) -> None:
        """Read the observations again if the KB changed since they were read (its ``data_version``):
        the arrays stored in the KB folder for this version, else one scan of the store (then stored)."""
        version = self.facts.data_version
        if version == self.version:
            return
        folder = self.facts.path
        observed = state.load(folder, version) if folder is not None else None
        if observed is None:
            observed = state.scan(self.facts)
            if folder is not None and version:
                try:
                    state.save(folder, version, observed)
                except OSError:
                    pass                          # a read-only folder: read again next time
        self.use(observed, version)

    def use(self, observed: state.Observed, version: object, objects: Sequence[str] | None = None,
            summed: "summary.Summary | None" = None) -> None:
        """Answer from ``observed`` (of data ``version``; ``summed``: its summary, else the folder's
        or computed); ``objects``: only these histories changed. Histories are encoded when first
        needed; what ``find`` needs of all objects is whole arrays (:mod:`linkkb.memory.summary`)."""
        self.observed = observed
        self.histories = state.HistoryMap(self.schema, observed)
        if objects is None:
            self.models = {}
        self.version, self.long_cache, self.rows, self.blocks, self._id_order = version, {}, {}, {}, None
        self.summary = summed or summary.summary_of(self.schema, observed, self.facts.path, version)
        self.ids = list(observed.object_ids)
        self.first, self.last = summary.sightings(self.summary)
        timed = self.last[np.isfinite(self.last)]
        self.clock = float(timed.max()) if len(timed) else math.nan
        self.digests = self.summary.digests()
        self.fixed = immutable_shares(self.schema, self.summary.counts)
        self.joint = self.summary.places

    def kept_answers(self, static: Any) -> kept.Answers:
        """The static answers about every object (:mod:`linkkb.memory.kept`), up to date."""
        key = static_key(static)
        held = self.answers.get(key)
        if held is None or len(held[1].digests) != len(self.ids) or not np.array_equal(held[1].digests, self.digests):
            self.answers[key] = (static, kept.brought_up_to_date(self, static, key, held[1] if held else None))
        return self.answers[key][1]

    def observed_more(self, before: str, observations: Sequence[Any], nodes: Sequence[str]) -> None:
        """``kb.observe`` wrote ``observations`` (node IRIs ``nodes``) on data version ``before``:
        fold them into the arrays (and the stored copy) instead of reading the store again."""
        if self.version != before or before == "":
            return
        rows = state.rows_of(self.facts, observations, nodes)
        observed = self.observed.appended(rows)
        summed = summary.extended(self.schema, self.summary, observed, len(self.observed))
        version, folder = self.facts.data_version, self.facts.path
        if folder is not None:
            try:
                state.save(folder, version, observed)
                summary.save(folder, version, summed)
            except OSError:
                pass
        self.use(observed, version, sorted({o for o, _, _ in rows}), summed)
        for static, _ in list(self.answers.values()):
            self.kept_answers(static)               # the kept answers of the objects seen, stored

    def history(self, object_id: object) -> History:
        """The history of one object; an unknown id raises with the nearest known ids."""
        self.refresh()
        oid = str(object_id)
        if oid not in self.histories:
            near = suggest(oid, list(self.histories))
            hint = f"; did you mean {' or '.join(repr(n) for n in near)}?" if near else ""
            raise QueryError(f"no observations of object {oid!r} in this KB{hint}")
        return self.histories[oid]

    def time(self, at: object, history: History | None = None) -> float:
        """``at`` in seconds (default: the KB's clock; NaN when no observation has a time). Before
        the first sighting of an object with no untimed observations is an error."""
        t = self.clock if at is None else parse_time(at)  # type: ignore[arg-type]
        if history is not None and len(history) and not history.n_untimed and t < float(history.times[0]):
            raise QueryError(f"{format_time(t)} is before the first sighting of object {history.object_id!r} "
                             f"({format_time(float(history.times[0]))}): nothing is known about it then")
        return t

    def at_text(self, t: float) -> str | None:
        return None if math.isnan(t) else format_time(t)

    # ---- the temporal reasoner -----------------------------------------------------------------
    def model(self, static: Any) -> Any:
        """The temporal reasoner fitted over ``static``: cached, else the one stored in the KB folder
        for that static reasoner (:mod:`linkkb.memory.temporal_store`), else fitted now (and stored)."""
        key = static_key(static)
        if key not in self.models:
            self.refresh()
            fitted = temporal_store.fitted(self, static)
            self.models[key] = (static, fitted)
        return self.models[key][1]

    # ---- the facade's entry points ----------------------------------------------------------------
    def ask_query(self, known: Any, target: Any, object_id: object, at: object, static: Any) -> ObjectDistribution:
        """``kb.ask(known, target, object=ID, at=TIME)``: hard known pairs are current evidence;
        several targets give a joint answer (the place roles as one joint place)."""
        if object_id is None:
            raise QueryError("at=TIME needs object=ID: a time asks about a known object's history (without "
                             "one the answer is about a new object and does not depend on the time)")
        query = known if isinstance(known, Query) else Query.make(known or {}, target if target is not None else ())
        if not query.hard:
            raise QueryError("an object-anchored question takes hard known pairs (role=value) only")
        pairs = [self.schema.canonical(r, v) for r, v in query.known]  # type: ignore[arg-type]
        if len(query.targets) > 1:
            return self.ask_joint(object_id, list(query.targets), static, at, pairs)
        return self.ask(object_id, query.target, static, at, pairs)

    # ---- asking about one object ------------------------------------------------------------------
    def ask(self, object_id: object, target: str, static: Any, at: object = None,
            known: Sequence[tuple[str, str]] = ()) -> ObjectDistribution:
        """The distribution of ``target`` for the known object at ``at`` (see the module docstring)."""
        h = self.history(object_id)
        t = self.time(at, h)
        rid = self.schema.role_id(target)
        role = self.schema.roles[rid]
        if role.mutable and rid not in h.roles:
            raise QueryError(f"{role.name!r} is multi-valued and mutable: object-anchored answers "
                             "cover single-valued mutable roles and the immutable ones")
        probs = self.role_probs(h, t, [rid], static, known)[0]
        sl = self.schema.role_slice(rid)
        return self.distribution((role.name,), list(role.values), probs[sl], static, h, t)

    def ask_joint(self, object_id: object, targets: list[str], static: Any, at: object = None,
                  known: Sequence[tuple[str, str]] = ()) -> ObjectDistribution:
        """Several roles of one object: the place roles among them as one joint place
        (:func:`linkkb.memory.places.joint`), the product with the others."""
        s = self.schema
        h = self.history(object_id)
        t = self.time(at, h)
        rids = [s.role_id(r) for r in targets]
        if len(set(rids)) != len(rids):
            raise QueryError(f"a target role is named twice: {targets}")
        probs = self.role_probs(h, t, rids, static, known)
        tables = [probs[i][s.role_slice(r)] for i, r in enumerate(rids)]
        values, scores = places.joint_of(s, rids, tables, h, self.joint)
        return self.distribution(tuple(s.roles[r].name for r in rids), values, scores, static, h, t)

    def role_probs(self, h: History, t: float, rids: Sequence[int], static: Any,
                   known: Sequence[tuple[str, str]] = ()) -> list[np.ndarray]:
        """(V,) per role: the temporal predictive of a tracked role, the observed shares of an
        immutable one."""
        seen = h.upto(t) if not math.isnan(t) else h.before(-math.inf)
        cols = [h.roles.index(r) for r in rids if r in h.roles]
        mutable = iter(self.mutable(seen, cols, t, static, known)) if cols else iter(())
        return [next(mutable) if r in h.roles else self.immutable(seen, r) for r in rids]

    def distribution(self, roles: tuple, values: list, probs: np.ndarray, static: Any, h: History,
                     t: float) -> ObjectDistribution:
        seen = h.upto(t) if not math.isnan(t) else h.before(-math.inf)
        base = Distribution.from_scores(roles, values, probs, "")
        name = getattr(static, "name", "")
        temporal = self.models[static_key(static)][1].name if static_key(static) in self.models else ""
        untimed = len(seen) == 0
        return ObjectDistribution(base.roles, base.values, base.probs, f"{temporal}+{name}" if temporal else "observed",
                                  h.object_id, self.at_text(t),
                                  None if untimed else format_time(float(seen.times[-1])),
                                  {r: list(v) for r, v in h.conflicts.items()}, untimed,
                                  untimed_note(h.object_id, h.n_untimed) if untimed else "")

    def immutable_all(self, h: History) -> np.ndarray:
        """(V,) for every immutable value: 1 if reported (a single-valued role reported with k
        different values: its shares), 1/K for a role never reported."""
        out = np.zeros(self.schema.n_values)
        for rid, role in enumerate(self.schema.roles):
            if role.mutable:
                continue
            if not role.multi_valued:
                out += self.immutable(h, rid)
                continue
            sl = self.schema.role_slice(rid)
            vals = [self.schema.value_id(r, v) for r, v in h.fixed if r == role.name]
            out[sl] = 1.0 / (sl.stop - sl.start) if not vals else 0.0
            out[vals] = 1.0
        return out

    def immutable(self, h: History, rid: int) -> np.ndarray:
        """Share of the object's observations that reported each value of an immutable role (uniform
        if never reported): conflicting reports keep their weights."""
        out = np.zeros(self.schema.n_values)
        name = self.schema.roles[rid].name
        for r, v in h.fixed:
            if r == name:
                out[self.schema.value_id(r, v)] = (h.counts or {}).get((r, v), 1)
        if not out.any():
            out[self.schema.role_slice(rid)] = 1.0
        return out / out.sum()

    def mutable(self, h: History, columns: Sequence[int], t: float, static: Any,
                known: Sequence[tuple[str, str]] = ()) -> np.ndarray:
        """(len(columns), V): the temporal reasoner's predictive of tracked columns at ``t``."""
        from linkkb.reasoners.temporal import Cursor, transitions

        if known:
            ids = {self.schema.value_id(r, v) for r, v in known}
            h = replace(h, fixed=tuple(h.fixed) + tuple(known), evidence=tuple(sorted(set(h.evidence) | ids)))
        model = self.model(static)
        at = 0.0 if math.isnan(t) else t
        cursors = [Cursor(h, at, j) for j in columns]
        data = (transitions(self.schema, cursors, static, self.long_cache) if known
                else self.transitions(cursors, static))
        return model.predict_transitions(data)

    def transitions(self, cursors: Sequence[Any], static: Any) -> Any:
        """:func:`transitions` with the static answers cached per (object, sightings, role): only the
        gaps depend on the time asked, so a repeated question costs no static predict call."""
        from linkkb.reasoners.temporal import Transitions, transitions

        key = static_key(static)
        keys = [(c.history.object_id, len(c.history), c.column, key) for c in cursors]
        miss = [i for i, k in enumerate(keys) if k not in self.rows]
        full = [i for i in miss if len(cursors[i].history) == len(self.histories[keys[i][0]])]
        if full:                                      # the latest sighting: a kept answer
            answers = self.kept_answers(static)
            for i in full:
                self.rows[keys[i]] = kept.row_of(self.schema, answers, self.observed.index[keys[i][0]], keys[i][2])
            miss = [i for i in miss if keys[i] not in self.rows]
        if miss:
            new = transitions(self.schema, [cursors[i] for i in miss], static, self.long_cache)
            for j, i in enumerate(miss):
                shift = cursors[i].at
                self.rows[keys[i]] = (new.cls[j], new.role[j], shift - new.gap_role[j], shift - new.gap_seen[j],
                                      new.last[j], new.same[j], new.long[j], new.own[j])
        rows = [self.rows[k] for k in keys]
        at = np.array([c.at for c in cursors])
        return Transitions(np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                           at - np.array([r[2] for r in rows]), at - np.array([r[3] for r in rows]),
                           np.array([r[4] for r in rows]), np.stack([r[5] for r in rows]),
                           np.stack([r[6] for r in rows]), np.full(len(rows), -1, np.int64),
                           np.stack([r[7] for r in rows]))


def immutable_matrix(schema: Any, observed: state.Observed) -> np.ndarray:
    """(objects, V) what :meth:`ObjectMemory.immutable_all` gives each object, for all at once."""
    V = schema.n_values
    row = np.repeat(observed.obj, np.diff(observed.indptr))
    n_obj = len(observed.object_ids)
    return immutable_shares(schema, np.bincount(row * V + observed.ids, minlength=n_obj * V).reshape(n_obj, V))


def immutable_shares(schema: Any, counts: np.ndarray) -> np.ndarray:
    """(objects, V) from ``counts[k, v]`` (observations of object k that reported v): a single-valued
    immutable role by the shares of the observations reporting each value, a multi-valued one 1 for
    each value ever reported, a role never reported uniform."""
    out = np.zeros(counts.shape)
    for rid, role in enumerate(schema.roles):
        if role.mutable:
            continue
        sl = schema.role_slice(rid)
        c = counts[:, sl].astype(np.float64) if not role.multi_valued else (counts[:, sl] > 0).astype(np.float64)
        total = c.sum(1, keepdims=True)
        share = c / np.maximum(total, 1.0) if not role.multi_valued else c
        out[:, sl] = np.where(total > 0, share, 1.0 / (sl.stop - sl.start))
    return out


def memory_of(facts: Any) -> ObjectMemory:
    """The object memory of a KB's facts (one per facts object, made on first use, gone with them);
    given a :class:`KnowledgeBase`, the memory of its facts."""
    facts = getattr(facts, "facts", facts)
    if facts not in _MEMORIES:
        _MEMORIES[facts] = ObjectMemory(facts)
    return _MEMORIES[facts]


def observed_more(facts: Any, before: str, observations: Sequence[Any], done: Any) -> None:
    """``kb.observe`` wrote ``observations`` on data version ``before`` (``done``: what ingest did):
    the KB's object memory, if it was made, folds them in (:meth:`ObjectMemory.observed_more`)."""
    memory = _MEMORIES.get(facts)
    if memory is not None and not done.skipped and len(done.nodes) == len(observations):
        memory.observed_more(before, observations, done.nodes)
