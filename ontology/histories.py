"""Object histories: one object's time-stamped observations, encoded for the temporal reasoners.

Why: a robot mostly meets objects it has already seen. What it saw of one object, and when, is the
evidence for where that object is *now*. This module turns the observations of one object (plain
:class:`Observation` objects with ISO-8601 ``time``) into arrays a reasoner can use without RDF:

- ``times[k]``: seconds since the epoch of sighting ``k`` (sorted, oldest first);
- ``values[k, r]``: the value id (global, as in :class:`Schema`) reported for the single-valued
  mutable role ``r`` at sighting ``k``, ``-1`` when the role was not reported;
- ``fixed``: the object's immutable pairs, the union over its sightings, with the conflicts (a
  single-valued immutable role reported with two different values) listed, never silently resolved:
  as evidence for other roles (:meth:`History.fixed_pairs`) a conflicting role counts with its
  most often reported value, and not at all when two values tie;
- ``untimed[k, r]``: the same as ``values`` for the observations without a time. An untimed
  observation is a sighting at some unknown moment before it was recorded: it counts towards the
  object's habits (its immutable pairs, how often each place was reported) but it is never the
  object's last sighting and never starts or ends a gap. The moment it was imported is not the
  moment it was seen.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Sequence

import numpy as np

from .errors import QueryError
from .schema import Schema
from .types import Observation

EPOCH = datetime(1970, 1, 1, tzinfo=timezone.utc)


def parse_time(text: "str | float | int | datetime") -> float:
    """Seconds since the epoch (UTC) of an ISO-8601 time (``2026-12-12T10:00:00Z``; a time without a
    zone is read as UTC), a ``datetime``, or a number of seconds. Raises :class:`QueryError` with the
    expected format on anything else."""
    if isinstance(text, bool):
        raise QueryError(f"cannot read {text!r} as a time: give an ISO-8601 time such as 2026-12-12T10:00:00Z")
    if isinstance(text, (int, float)):
        return float(text)
    if isinstance(text, datetime):
        dt = text
    else:
        s = str(text).strip()
        try:
            dt = datetime.fromisoformat(s[:-1] + "+00:00" if s.endswith(("Z", "z")) else s)
        except ValueError:
            raise QueryError(f"cannot read {text!r} as a time: give an ISO-8601 time such as "
                             "2026-12-12T10:00:00Z") from None
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=timezone.utc)
    return (dt - EPOCH).total_seconds()


def format_time(seconds: float) -> str:
    """The ISO-8601 UTC text of ``seconds`` since the epoch (``2026-12-12T10:00:00Z``)."""
    dt = datetime.fromtimestamp(float(seconds), tz=timezone.utc)
    return dt.isoformat(timespec="seconds").replace("+00:00", "Z")


def tracked_roles(schema: Schema) -> list[int]:
    """Role ids a temporal reasoner tracks: the single-valued mutable roles (room, location, ...)."""
    return [i for i, r in enumerate(schema.roles) if r.mutable and not r.multi_valued]


@dataclass
class History:
    """One object's sightings (see the module docstring)."""

    object_id: str
    times: np.ndarray                      # (k,) float seconds, sorted
    values: np.ndarray                     # (k, n_tracked) int64 value ids, -1 = not reported
    roles: tuple[int, ...]                 # the tracked role ids (columns of ``values``)
    fixed: tuple[tuple[str, str], ...]     # immutable pairs (all values ever reported)
    conflicts: dict[str, tuple[str, ...]]  # single-valued immutable role -> the differing values
    counts: dict[tuple[str, str], int] | None = None   # immutable pair -> sightings that reported it
    evidence: tuple[int, ...] = ()         # value ids of ``fixed_pairs()`` (sorted)
    untimed: np.ndarray | None = None      # (m, n_tracked) like ``values``, for the untimed observations

    def __len__(self) -> int:
        return len(self.times)

    @property
    def n_untimed(self) -> int:
        """How many of the object's observations had no time."""
        return 0 if self.untimed is None else len(self.untimed)

    def own_reports(self, column: int) -> np.ndarray:
        """The value ids reported for tracked column ``column``: untimed observations and sightings."""
        col = self.values[:, column]
        if self.n_untimed:
            col = np.concatenate([self.untimed[:, column], col])   # type: ignore[index]
        return col[col >= 0]

    def _first(self, k: int) -> "History":
        return History(self.object_id, self.times[:k], self.values[:k], self.roles, self.fixed, self.conflicts,
                       self.counts, self.evidence, self.untimed)

    def before(self, t: float) -> "History":
        """The sightings strictly before ``t`` (what is known when asking about time ``t``; the
        untimed observations are kept: they tell habits, not when)."""
        return self._first(int(np.searchsorted(self.times, t, side="left")))

    def upto(self, t: float) -> "History":
        """The sightings at or before ``t`` (and the untimed observations)."""
        return self._first(int(np.searchsorted(self.times, t, side="right")))

    def last_seen(self, column: int) -> tuple[int, float]:
        """(value id, time) of the latest sighting that reported tracked column ``column``;
        ``(-1, nan)`` when it was never reported."""
        hit = np.flatnonzero(self.values[:, column] >= 0)
        if not len(hit):
            return -1, float("nan")
        k = int(hit[-1])
        return int(self.values[k, column]), float(self.times[k])

    def fixed_pairs(self) -> tuple[tuple[str, str], ...]:
        """The immutable pairs used as knowns: a conflicting role by its most often reported value
        (dropped on a tie). The immutable pairs of one history are the same at every time: a
        conflict is about the object, not about when it was seen."""
        out = []
        for r, v in self.fixed:
            if r not in self.conflicts:
                out.append((r, v))
                continue
            counts = self.counts or {}
            n = [counts.get((r, x), 0) for x in self.conflicts[r]]
            best = max(n)
            if n.count(best) == 1 and counts.get((r, v), 0) == best:
                out.append((r, v))
        return tuple(out)


def readable_time(text: "str | None") -> float:
    """Seconds since the epoch of a stored time, NaN for none or one that cannot be read (an
    unreadable time makes its observation untimed rather than breaking the object's history)."""
    if text is None or text == "":
        return float("nan")
    try:
        return parse_time(text)
    except (QueryError, OverflowError):
        return float("nan")


def encode_history(schema: Schema, observations: Sequence[Observation], object_id: str = "",
                   names: dict | None = None) -> History:
    """Encode one object's observations (any order). Those with a time are its sightings, in time
    order; those without one (or with an unreadable one) are its untimed observations (the module
    docstring). Value names are canonicalised by the schema; ``names`` (a dict shared over many
    calls) caches the lookups."""
    names = {} if names is None else names
    ids = []
    for o in observations:
        row = []
        for pair in o.pairs:
            if pair not in names:
                rid = schema.role_id(pair[0])
                names[pair] = schema.value_id(rid, pair[1])
            row.append(names[pair])
        ids.append(row)
    times = np.array([readable_time(o.time) for o in observations], dtype=np.float64)
    oid = object_id or (observations[0].object_id if observations else "") or ""
    return encode_ids(schema, str(oid), times, ids)


def encode_ids(schema: Schema, object_id: str, times: np.ndarray, ids: Sequence[Sequence[int]]) -> History:
    """One object's history from its observations as arrays: ``times[i]`` (NaN: untimed) and the
    global value ids of observation ``i`` (what a scan of the store returns, no names)."""
    roles = tracked_roles(schema)
    col = np.full(len(schema.roles), -1, dtype=np.int64)
    col[roles] = np.arange(len(roles))
    value_role = np.asarray(schema.value_role)
    times = np.asarray(times, dtype=np.float64)
    timed = np.flatnonzero(~np.isnan(times))
    order = np.concatenate([timed[np.argsort(times[timed], kind="stable")], np.flatnonzero(np.isnan(times))])
    rows = np.full((len(ids), len(roles)), -1, dtype=np.int64)
    fixed: dict[str, list[str]] = {}
    counts: dict[tuple[str, str], int] = {}
    for k, i in enumerate(order):                      # oldest first, the untimed ones last
        for vid in ids[i]:
            rid = int(value_role[vid])
            if col[rid] >= 0:
                rows[k, col[rid]] = vid
            elif not schema.roles[rid].mutable:
                name, canon = schema.value_name(vid)
                counts[(name, canon)] = counts.get((name, canon), 0) + 1
                seen = fixed.setdefault(name, [])
                if canon not in seen:
                    seen.append(canon)
    conflicts = {r: tuple(vs) for r, vs in fixed.items()
                 if len(vs) > 1 and not schema.role(r).multi_valued}
    pairs = tuple((r, v) for r, vs in fixed.items() for v in vs)
    n = len(timed)
    h = History(object_id, times[order[:n]], rows[:n], tuple(roles), pairs, conflicts, counts,
                untimed=rows[n:] if len(rows) > n else None)
    h.evidence = tuple(sorted({schema.value_id(r, v) for r, v in h.fixed_pairs()}))
    return h


def encode_many(schema: Schema, object_ids: Sequence[str], obj: np.ndarray, times: np.ndarray,
                indptr: np.ndarray, ids: np.ndarray) -> dict[str, History]:
    """The histories of many objects at once from flat arrays: observation ``i`` is of object
    ``object_ids[obj[i]]`` at ``times[i]`` (NaN: untimed) with value ids ``ids[indptr[i]:indptr[i+1]]``.
    The same histories as :func:`encode_ids` object by object, with the work done on whole arrays."""
    roles = tracked_roles(schema)
    n, n_obj = len(obj), len(object_ids)
    col = np.full(len(schema.roles), -1, dtype=np.int64)
    col[roles] = np.arange(len(roles))
    value_role = np.asarray(schema.value_role)
    untimed = np.isnan(times)
    # observations in order: by object, timed ones by time, then the untimed ones
    order = np.lexsort((np.where(untimed, 0.0, times), untimed, obj))
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    row = np.repeat(np.arange(n), np.diff(indptr))
    role = value_role[ids] if len(ids) else np.zeros(0, np.int64)
    values = np.full((n, len(roles)), -1, dtype=np.int64)
    tracked = col[role] >= 0
    values[rank[row[tracked]], col[role[tracked]]] = ids[tracked]
    mutable = np.array([r.mutable for r in schema.roles], dtype=bool)
    fixed_sel = ~tracked & ~mutable[role] if len(ids) else np.zeros(0, bool)
    key = obj[row[fixed_sel]] * schema.n_values + ids[fixed_sel]
    first = rank[row[fixed_sel]] * max(len(ids), 1) + np.flatnonzero(fixed_sel)     # time order, then as listed
    by_key = np.argsort(key, kind="stable")
    ks = key[by_key]
    start = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]]) if len(ks) else np.zeros(0, np.int64)
    uniq, count = ks[start], np.diff(np.r_[start, len(ks)])
    first_at = np.minimum.reduceat(first[by_key], start) if len(ks) else first
    pick = np.lexsort((first_at, uniq // schema.n_values))
    uniq, count = uniq[pick], count[pick]
    bounds_fixed = np.searchsorted(uniq // schema.n_values, np.arange(n_obj + 1))
    sorted_obj = obj[order]
    bounds = np.searchsorted(sorted_obj, np.arange(n_obj + 1))
    n_timed = np.bincount(obj[~untimed], minlength=n_obj)
    times_sorted = times[order]
    vid = {schema.value_name(g): g for g in range(schema.n_values)}      # (role, value) -> id, no parsing
    out = {}
    for k, oid in enumerate(object_ids):
        a, b = bounds[k], bounds[k + 1]
        if a == b:
            continue
        fixed: dict[str, list[str]] = {}
        counts: dict[tuple[str, str], int] = {}
        for u, c in zip(uniq[bounds_fixed[k]:bounds_fixed[k + 1]], count[bounds_fixed[k]:bounds_fixed[k + 1]]):
            name, canon = schema.value_name(int(u % schema.n_values))
            counts[(name, canon)] = int(c)
            fixed.setdefault(name, []).append(canon)
        conflicts = {r: tuple(vs) for r, vs in fixed.items() if len(vs) > 1 and not schema.role(r).multi_valued}
        m = a + int(n_timed[k])
        h = History(str(oid), times_sorted[a:m], values[a:m], tuple(roles),
                    tuple((r, v) for r, vs in fixed.items() for v in vs), conflicts, counts,
                    untimed=values[m:b] if b > m else None)
        h.evidence = tuple(sorted({vid[p] for p in h.fixed_pairs()}))
        out[str(oid)] = h
    return out


def group_by_object(observations: Sequence[Observation]) -> dict[str, list[Observation]]:
    """Observations grouped by object id (in first-seen order); observations without an id are skipped."""
    out: dict[str, list[Observation]] = {}
    for o in observations:
        if o.object_id is not None:
            out.setdefault(o.object_id, []).append(o)
    return out
