"""What object memory reads off all observations at once, kept in the KB folder with the data version.

Why: before its first answer, object memory needs, for every known object, how often each value was
reported (its immutable pairs' shares), how often the place roles were reported together (the KB's
joint place), the first and latest sighting, and a digest of its observations (to tell which kept
answers still hold, :mod:`linkkb.memory.kept`). Each is a walk over every value of every
observation (two million at 100k observations), in every new process. All of them are sums or
extremes over observations, so they are kept in ``DIR/memory/summary.safetensors`` and extended by
new observations in place (``kb.observe``): a new process reads a few arrays. When the file is
missing or of another data version they are computed from the observation arrays (and stored).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from linkkb.facts.observed import STATE_DIR, Observed, read_arrays, write_arrays

from . import places

FILE = "summary.safetensors"
FORMAT = 1
MASK = np.uint64(0xFFFFFFFFFFFFFFFF)


@dataclass
class Summary:
    """Per object ``k`` (the order of ``Observed.object_ids``): ``counts[k, v]`` observations that
    reported value ``v``; ``n_obs``; ``first`` (its first timed sighting, -inf when it has untimed
    observations or no timed one) and ``last`` (-inf: none); ``untimed`` observations; ``sums``
    (the digest before mixing). ``places``: the place roles' co-report tables."""

    counts: np.ndarray
    n_obs: np.ndarray
    first: np.ndarray
    last: np.ndarray
    untimed: np.ndarray
    sums: np.ndarray
    places: dict[tuple[int, int], np.ndarray]

    def digests(self) -> np.ndarray:
        """(objects,) uint64: each object's observations (times, value ids, order) digested."""
        return mix(self.sums)


def mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser on uint64 arrays (wrapping arithmetic)."""
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & MASK
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def empty(schema: Any, n_obj: int = 0) -> Summary:
    rids = places.place_roles(schema)
    tables = {(c, f): np.zeros((len(schema.roles[c].values), len(schema.roles[f].values)))
              for c, f in zip(rids, rids[1:])}
    return Summary(np.zeros((n_obj, schema.n_values)), np.zeros(n_obj, np.int64), np.full(n_obj, np.inf),
                   np.full(n_obj, -np.inf), np.zeros(n_obj, np.int64), np.zeros(n_obj, np.uint64), tables)


def grown(s: Summary, n_obj: int) -> Summary:
    """``s`` with rows for objects first seen since."""
    more = n_obj - len(s.n_obs)
    if more <= 0:
        return s
    e = empty_like(s, more)
    return Summary(np.concatenate([s.counts, e.counts]), np.concatenate([s.n_obs, e.n_obs]),
                   np.concatenate([s.first, e.first]), np.concatenate([s.last, e.last]),
                   np.concatenate([s.untimed, e.untimed]), np.concatenate([s.sums, e.sums]), s.places)


def empty_like(s: Summary, n_obj: int) -> Summary:
    return Summary(np.zeros((n_obj, s.counts.shape[1])), np.zeros(n_obj, np.int64), np.full(n_obj, np.inf),
                   np.full(n_obj, -np.inf), np.zeros(n_obj, np.int64), np.zeros(n_obj, np.uint64), {})


def extended(schema: Any, base: Summary | None, observed: Observed, start: int) -> Summary:
    """``base`` (the summary of observations ``:start``; None: of none) with observations
    ``start:`` of ``observed`` added."""
    n_obj, V = len(observed.object_ids), schema.n_values
    out = grown(empty(schema, 0) if base is None else base, n_obj)
    out = Summary(out.counts.copy(), out.n_obs.copy(), out.first.copy(), out.last.copy(), out.untimed.copy(),
                  out.sums.copy(), {k: v.copy() for k, v in out.places.items()})
    new = observed.tail(start)
    obj = new.obj
    if not len(obj):
        return out
    row = np.repeat(obj, np.diff(new.indptr))
    out.counts += np.bincount(row * V + new.ids, minlength=n_obj * V).reshape(n_obj, V)
    for key, table in places.place_counts(schema, new).items():
        out.places[key] += table
    timed = ~np.isnan(new.times)
    np.fmin.at(out.first, obj[timed], new.times[timed])
    np.fmax.at(out.last, obj[timed], new.times[timed])
    out.untimed += np.bincount(obj[~timed], minlength=n_obj)
    # each observation's rank among its object's observations (for the digest: order matters)
    order = np.argsort(obj.astype(np.uint16) if n_obj <= 1 << 16 else obj, kind="stable")
    starts = np.searchsorted(obj[order], np.arange(n_obj))
    rank = np.empty(len(obj), np.int64)
    rank[order] = np.arange(len(obj)) - starts[obj[order]]
    rank += out.n_obs[obj]
    table = mix(np.arange(V, dtype=np.uint64) + np.uint64(0xA5A5))         # a random word per value id
    per_value = np.concatenate([np.zeros(1, np.uint64), np.cumsum(table[new.ids], dtype=np.uint64)])
    values = per_value[new.indptr[1:]] - per_value[new.indptr[:-1]]
    with np.errstate(over="ignore"):
        word = mix(values ^ mix(new.times.view(np.uint64)) ^ mix(rank.astype(np.uint64) + np.uint64(0x51ED)))
    np.add.at(out.sums, obj, word)                 # uint64: wraps
    out.n_obs += np.bincount(obj, minlength=n_obj)
    return out


def sightings(s: Summary) -> tuple[np.ndarray, np.ndarray]:
    """(first, last) per object as object memory ranks by them (the :class:`Summary` docstring)."""
    first = np.where((s.untimed > 0) | ~np.isfinite(s.first), -np.inf, s.first)
    return first, s.last


def summary_of(schema: Any, observed: Observed, folder: Path | None, version: object) -> Summary:
    """The folder's summary of data ``version``, else computed from ``observed`` (and stored)."""
    got = load(folder, str(version), schema, len(observed.object_ids)) if folder is not None and version else None
    if got is None:
        got = extended(schema, None, observed, 0)
        if folder is not None and version:
            try:
                save(folder, str(version), got)
            except OSError:
                pass                                 # a read-only folder: computed again next time
    return got


def load(folder: Path, version: str, schema: Any, n_obj: int) -> Summary | None:
    got = read_arrays(Path(folder) / STATE_DIR / FILE, {"format": str(FORMAT), "data_version": version})
    if got is None:
        return None
    t, meta = got
    try:
        keys = [tuple(k) for k in json.loads(meta["places"])]
        s = Summary(t["counts"], t["n_obs"], t["first"], t["last"], t["untimed"], t["sums"],
                    {k: t[f"places.{i}"] for i, k in enumerate(keys)})  # type: ignore[misc]
    except (KeyError, TypeError, json.JSONDecodeError):
        return None
    return s if s.counts.shape == (n_obj, schema.n_values) else None


def save(folder: Path, version: str, s: Summary) -> None:
    """Write the summary with its data version (atomically)."""
    keys = list(s.places)
    arrays = {"counts": s.counts, "n_obs": s.n_obs, "first": s.first, "last": s.last, "untimed": s.untimed,
              "sums": s.sums, **{f"places.{i}": s.places[k] for i, k in enumerate(keys)}}
    write_arrays(Path(folder) / STATE_DIR / FILE, arrays,
                 {"format": str(FORMAT), "data_version": version, "places": json.dumps([list(k) for k in keys])})
