"""Several sensors' readings of one object -> one observation or one query, conflicts reported.

- hard readings of a single-valued role that disagree are a :class:`Conflict`: the role is left
  out of the result and the conflict names each sensor's value (never resolved silently);
- hard readings of a multi-valued role (color) are united;
- likelihoods of one role multiply (independent sensors); if together they rule out every value,
  that is a conflict too;
- a hard reading and soft evidence on one role: the hard value is kept when the soft evidence
  allows it (noted), otherwise it is a conflict.

``Merged.observation()`` holds only hard values (an observation is a fact; soft evidence is listed
in ``notes``); ``Merged.query(targets)`` holds hard and soft evidence. ``record(kb, merged, ...)``
stores the observation with each reading's sensor, confidence and time as PROV-O.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

from linkkb.ontology import Observation, Query, load_schema
from linkkb.ontology.evidence import BELIEF, LIKELIHOOD, SoftEvidence, likelihood

from .evidence import PerceptionError, Reading

if TYPE_CHECKING:
    from linkkb.protocol import KnowledgeBaseAPI


@dataclass(frozen=True)
class Conflict:
    role: str
    claims: tuple[tuple[str, str], ...]      # (sensor, what it said)
    reason: str

    def __str__(self) -> str:
        said = "; ".join(f"{s} says {v}" for s, v in self.claims)
        return f"{self.role}: {said} ({self.reason}); left out"


@dataclass
class Merged:
    hard: dict[str, list[str]] = field(default_factory=dict)
    soft: dict[str, SoftEvidence] = field(default_factory=dict)
    conflicts: list[Conflict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    readings: list[Reading] = field(default_factory=list)

    def query(self, targets: "str | Sequence[str]") -> Query:
        known: dict[str, Any] = {r: (v[0] if len(v) == 1 else list(v)) for r, v in self.hard.items()}
        known.update(self.soft)
        return Query.make(known, targets)

    def observation(self, object_id: object = None, time: str | None = None, source: str | None = None) -> Observation:
        if not self.hard:
            raise PerceptionError("the merged readings hold no hard value to observe"
                                  + (f" (conflicts: {'; '.join(map(str, self.conflicts))})" if self.conflicts else ""))
        pairs = [(r, v) for r, vs in self.hard.items() for v in vs]
        return Observation.make(pairs, object_id, time=time, source=source)


def merge(readings: Sequence[Reading], schema: str = "link") -> Merged:
    """Merge readings of ONE object (see the module docstring for the rules)."""
    sch = load_schema(schema)
    if not readings:
        raise PerceptionError("no readings to merge")
    out = Merged(readings=list(readings))
    by_role: dict[str, list[Reading]] = {}
    for r in readings:
        if not isinstance(r, Reading):
            raise PerceptionError(f"not a Reading: {r!r}")
        role = sch.role(r.role).name
        by_role.setdefault(role, []).append(r)
    for role, rs in by_role.items():
        multi = sch.role(role).multi_valued
        hard = [r for r in rs if r.hard]
        soft = [r for r in rs if not r.hard]
        values: list[str] = []
        if hard:
            canon = [(r.sensor, [sch.canonical(role, v)[1] for v in r.values]) for r in hard]
            if multi:
                values = list(dict.fromkeys(v for _, vs in canon for v in vs))
            else:
                distinct = {tuple(vs) for _, vs in canon}
                if len(distinct) > 1 or any(len(vs) > 1 for _, vs in canon):
                    out.conflicts.append(Conflict(role, tuple((s, ",".join(vs)) for s, vs in canon),
                                                  "sensors disagree"))
                    continue
                values = canon[0][1]
        combined = None
        if soft:
            combined, problem = _combine(role, soft, sch)
            if problem:
                out.conflicts.append(Conflict(role, tuple((r.sensor, _show(r.soft)) for r in soft), problem))
                continue
        if values and combined is not None:
            allowed = {sch.canonical(role, v)[1] for v, w in combined if w > 0}
            if not set(values) & allowed:
                claims = tuple([(r.sensor, ",".join(r.values)) for r in hard] + [(r.sensor, _show(r.soft)) for r in soft])
                out.conflicts.append(Conflict(role, claims, "the hard value has zero weight under the soft evidence"))
                continue
            out.notes.append(f"{role}: kept the measured {','.join(values)}; soft evidence from "
                             f"{', '.join(r.sensor for r in soft)} agrees with it")
            combined = None
        if values:
            out.hard[role] = values
        elif combined is not None:
            out.soft[role] = combined
            out.notes.append(f"{role}: soft evidence ({combined.kind}) from {', '.join(r.sensor for r in soft)} "
                             "goes into queries, not into the observation")
    return out


def _combine(role: str, soft: list[Reading], sch) -> tuple[SoftEvidence | None, str]:
    kinds = {r.soft.kind for r in soft}
    if BELIEF in kinds and len(soft) > 1:
        return None, "a belief cannot be combined with other soft evidence on the same role"
    if kinds == {BELIEF}:
        return soft[0].soft, ""
    acc: dict[str, float] | None = None
    for r in soft:
        assert r.soft is not None and r.soft.kind == LIKELIHOOD
        cur = {sch.canonical(role, v)[1]: w for v, w in r.soft}
        acc = cur if acc is None else {v: acc[v] * w for v, w in cur.items() if v in acc}
    if not acc or not any(w > 0 for w in acc.values()):
        return None, "together the likelihoods rule out every value"
    return likelihood(acc, role), ""


def _show(s: SoftEvidence | None) -> str:
    if s is None:
        return ""
    top = sorted(s, key=lambda kv: -kv[1])[:3]
    return f"{s.kind} " + ", ".join(f"{v}:{w:.2g}" for v, w in top)


def record(kb: "KnowledgeBaseAPI", merged: Merged, object_id: object, time: str | None = None, run: str | None = None) -> str:
    """Store the merged hard values as one observation of ``object_id`` with PROV-O provenance of
    every reading (sensor, confidence, time, role). Conflicting roles are not stored. Returns the
    observation IRI."""
    return kb.observe_readings(merged.observation(object_id, time=time), merged.readings, run=run)
