"""The static answers object memory needs about every known object, kept in the KB folder.

Why: ``find`` asks the temporal reasoner about every known object at once. What it needs from the
static reasoner (``p_same`` given the object's latest sighting, ``p_long`` given its immutable
pairs, the object's own reports, for each tracked role) depends on the object's history and the
static model, never on the time asked. Computing it means loading the static model (torch, for a
network) and a predict call over every object, in every new process. So it is kept:
``DIR/memory/answers-<static>.safetensors`` holds, per object and tracked role, the encoded
question at the object's latest sighting (:class:`linkkb.reasoners.temporal.Transitions` with
absolute times instead of gaps), with the static model's key (its name and weights hash, so a
retrained model is never answered for by the old one's rows) and a digest of each object's
observations (:meth:`linkkb.facts.observed.Observed.digests`). A reader reuses every row whose
object's digest still matches and recomputes only the others (objects observed since, new ones), so
``observe``, ``import`` and SPARQL updates need no hook of their own; ``kb.observe`` brings the kept
rows up to date at once. Each role's answers are kept over that role's values only (the static
contract puts nothing elsewhere), in and out of the folder alike.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from linkkb.facts.observed import STATE_DIR, read_arrays, write_arrays
from linkkb.ontology.histories import tracked_roles

FORMAT = 1
SCALARS = ("cls", "t_role", "t_seen", "last")
TABLES = ("same", "long", "own")


def storable(static_key: str) -> bool:
    """Whether answers of this static model can be kept: it is known by a weights hash
    (``name:hash``), not only by this process (``name@id``)."""
    return ":" in static_key


def answers_path(folder: Path, static_key: str) -> Path:
    name = static_key.split(":", 1)[0].replace("/", "_")
    return Path(folder) / STATE_DIR / f"answers-{name}.safetensors"


@dataclass
class Answers:
    """Per object (rows, in the memory's object order) and tracked role (columns): ``cls``,
    ``t_role`` / ``t_seen`` (when the role was last reported / the object last seen), ``last`` (the
    value then), and per column ``same`` / ``long`` / ``own`` over the role's values."""

    static_key: str
    digests: np.ndarray
    cls: np.ndarray
    t_role: np.ndarray
    t_seen: np.ndarray
    last: np.ndarray
    tables: dict[str, list[np.ndarray]]

    def take(self, keep: np.ndarray) -> "Answers":
        """The rows ``keep`` (-1: a row of zeros, to be computed)."""
        def pick(a: np.ndarray) -> np.ndarray:
            out = a[np.maximum(keep, 0)]
            out[keep < 0] = 0
            return out
        return Answers(self.static_key, pick(self.digests), pick(self.cls), pick(self.t_role), pick(self.t_seen),
                       pick(self.last), {k: [pick(t) for t in ts] for k, ts in self.tables.items()})


def empty(schema: Any, static_key: str, n: int) -> Answers:
    roles = tracked_roles(schema)
    size = [len(schema.roles[r].values) for r in roles]
    c = len(roles)
    return Answers(static_key, np.zeros(n, np.uint64), np.full((n, c), -1, np.int64), np.zeros((n, c)),
                   np.zeros((n, c)), np.full((n, c), -1, np.int64), {k: [np.zeros((n, m)) for m in size] for k in TABLES})


def brought_up_to_date(memory: Any, static: Any, static_key: str, held: "Answers | None") -> Answers:
    """The answers for the memory's objects now: ``held`` (or the folder's) where an object's
    digest matches, computed for the others (and stored when anything was computed)."""
    digests, ids = memory.digests, memory.ids
    folder = memory.facts.path
    if held is None and folder is not None and storable(static_key):
        held = load(folder, static_key, memory.schema)
    keep = np.full(len(ids), -1, np.int64)
    if held is not None and held.static_key == static_key:
        index = {d: i for i, d in enumerate(held.digests.tolist())}
        keep = np.array([index.get(d, -1) for d in digests.tolist()], dtype=np.int64)
    out = held.take(keep) if held is not None and (keep >= 0).any() else empty(memory.schema, static_key, len(ids))
    todo = np.flatnonzero(keep < 0)
    if len(todo):
        fill(memory, static, out, todo)
        out.digests[todo] = digests[todo]
        if folder is not None and storable(static_key) and getattr(static, "key", static_key) == static_key:
            try:
                save(folder, out, memory.schema)
            except OSError:
                pass                                   # a read-only folder: computed again next time
    return out


def fill(memory: Any, static: Any, out: Answers, rows: np.ndarray) -> None:
    """Compute the answers of objects ``rows`` (indices into ``memory.ids``) into ``out``."""
    from linkkb.reasoners.temporal import Cursor, transitions

    s = memory.schema
    roles = tracked_roles(s)
    every = memory.histories.all() if len(rows) > 20 else memory.histories    # many: encoded together
    hs = [every[memory.ids[i]] for i in rows]
    cursors = [Cursor(h, float(h.times[-1]) if len(h) else 0.0, j) for h in hs for j in range(len(roles))]
    data = transitions(s, cursors, static, memory.long_cache)
    at = np.array([c.at for c in cursors]).reshape(len(rows), len(roles))
    c = len(roles)
    out.cls[rows] = data.cls.reshape(-1, c)
    out.t_role[rows] = at - data.gap_role.reshape(-1, c)
    out.t_seen[rows] = at - data.gap_seen.reshape(-1, c)
    out.last[rows] = data.last.reshape(-1, c)
    for name in TABLES:
        full = getattr(data, name).reshape(len(rows), c, -1)
        for j, r in enumerate(roles):
            out.tables[name][j][rows] = full[:, j, s.role_slice(r)]


def transitions_of(schema: Any, answers: Answers, rows: np.ndarray, cols: list[int], at: float) -> Any:
    """The :class:`Transitions` of objects ``rows`` x tracked columns ``cols`` asked at ``at``
    (row-major: object, then column), over all value ids."""
    from linkkb.reasoners.temporal import Transitions

    roles = tracked_roles(schema)
    n, V = len(rows) * len(cols), schema.n_values
    tables = {k: np.zeros((len(rows), len(cols), V)) for k in TABLES}
    for i, j in enumerate(cols):
        sl = schema.role_slice(roles[j])
        for k in TABLES:
            tables[k][:, i, sl] = answers.tables[k][j][rows]
    grid = np.ix_(rows, cols)
    return Transitions(answers.cls[grid].ravel(), np.tile(np.asarray(roles)[cols], len(rows)),
                       at - answers.t_role[grid].ravel(), at - answers.t_seen[grid].ravel(),
                       answers.last[grid].ravel(), tables["same"].reshape(n, V), tables["long"].reshape(n, V),
                       np.full(n, -1, np.int64), tables["own"].reshape(n, V))


def row_of(schema: Any, answers: Answers, k: int, j: int) -> tuple:
    """One kept (object ``k``, column ``j``) row as the memory's per-question cache holds it:
    (cls, role, t_role, t_seen, last, same, long, own), the tables over all value ids."""
    r = tracked_roles(schema)[j]
    sl = schema.role_slice(r)

    def full(name: str) -> np.ndarray:
        out = np.zeros(schema.n_values)
        out[sl] = answers.tables[name][j][k]
        return out
    return (answers.cls[k, j], r, answers.t_role[k, j], answers.t_seen[k, j], answers.last[k, j],
            full("same"), full("long"), full("own"))


# ---- kept in the KB folder ---------------------------------------------------------------------------
def load(folder: Path, static_key: str, schema: Any) -> Answers | None:
    """The kept answers of the static model ``static_key``; None when absent, of another model or
    schema, or unreadable."""
    want = {"format": str(FORMAT), "static": static_key, "roles": json.dumps(tracked_roles(schema)),
            "n_values": str(schema.n_values)}
    got = read_arrays(answers_path(folder, static_key), want)
    if got is None:
        return None
    t = got[0]
    try:
        c = len(tracked_roles(schema))
        return Answers(static_key, t["digests"], t["cls"], t["t_role"], t["t_seen"], t["last"],
                       {k: [t[f"{k}.{j}"] for j in range(c)] for k in TABLES})
    except KeyError:
        return None


def save(folder: Path, answers: Answers, schema: Any) -> None:
    """Write the answers in one file (atomically)."""
    n_cols = answers.cls.shape[1]
    arrays = {"digests": answers.digests, **{k: getattr(answers, k) for k in SCALARS},
              **{f"{k}.{j}": answers.tables[k][j] for k in TABLES for j in range(n_cols)}}
    write_arrays(answers_path(folder, answers.static_key), arrays,
                 {"format": str(FORMAT), "static": answers.static_key, "roles": json.dumps(tracked_roles(schema)),
                  "n_values": str(schema.n_values)})
