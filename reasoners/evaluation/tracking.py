"""The ``object-tracking`` task: predict a known object's mutable roles at a later sighting.

Protocol: a temporal world (:mod:`linkkb.ontology.generators.temporal`) is split by object 70/30
(seeded). The static reasoner and the temporal reasoner learn from the training objects' full
histories. For every test object and every sighting ``k >= 1``, each reported tracked role is
predicted from the sightings before ``k`` only. Scores (MRR with realistic ranks, NLL in nats) are
binned by the time since the object was last seen, for

- ``temporal``: the temporal reasoner (default ``persistence``) over the static reasoner;
- ``last-seen``: the role's last reported value (ties among the others broken by the habit);
- ``habit``: the static reasoner given the object's immutable pairs, no memory (the class answer);
- ``own``: the object's own earlier reports of the role, counted, with the ``habit`` answer as one
  pseudo-count (its own habits, no recency);
- ``filter``: the exact filter of the world (the ceiling); ``ratio`` = MRR / filter's MRR.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from linkkb.ontology import Dataset, Schema
from linkkb.ontology.histories import History, encode_history, group_by_object

from ..metrics import nll, realistic_rank
from ..registry import create, get_reasoner
from ..temporal import Cursor, Transitions, role_mask, training_cursors, transitions

BINS = ((0, 600, "< 10 min"), (600, 3600, "10 min - 1 h"), (3600, 4 * 3600, "1 - 4 h"),
        (4 * 3600, 12 * 3600, "4 - 12 h"), (12 * 3600, 86400, "12 h - 1 d"), (86400, float("inf"), "> 1 d"))
METHODS = ("temporal", "last-seen", "habit", "own", "filter")
LAST_SEEN_EPS = 0.01


@dataclass
class TrackingResult:
    """Per-bin MRR / NLL / n of each method, plus the protocol and timings."""

    world: str
    static: str
    temporal: str
    bins: list[dict[str, Any]] = field(default_factory=list)
    overall: dict[str, dict[str, float]] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"world": self.world, "static": self.static, "temporal": self.temporal,
                "bins": self.bins, "overall": self.overall, "info": self.info}

    def table(self) -> str:
        head = f"{'since last seen':<14} {'n':>5}  " + "  ".join(f"{m + ' MRR':>14} {'NLL':>6}" for m in METHODS)
        head += f"  {'ratio':>6} {'ls':>6} {'hab':>6}"
        lines = [f"object-tracking on {self.world}: static {self.static}, temporal {self.temporal}", head]
        for b in self.bins + [{"bin": "all", **self.overall}]:
            if not b.get("n"):
                continue
            cells = "  ".join(f"{b[m]['mrr']:>14.3f} {b[m]['nll']:>6.3f}" for m in METHODS)
            f = b["filter"]["mrr"]
            lines.append(f"{b['bin']:<14} {b['n']:>5}  {cells}  {b['temporal']['mrr'] / f:>6.3f} "
                         f"{b['last-seen']['mrr'] / f:>6.3f} {b['habit']['mrr'] / f:>6.3f}")
        return "\n".join(lines)


def split_objects(ids: Sequence[str], seed: int, fraction: float = 0.7) -> tuple[list[str], list[str]]:
    """Object ids split ``fraction`` / rest by a seeded permutation."""
    ids = sorted(ids, key=lambda s: (len(s), s))
    perm = np.random.default_rng([seed, 0x7AC]).permutation(len(ids))
    n = int(round(fraction * len(ids)))
    return [ids[i] for i in perm[:n]], [ids[i] for i in perm[n:]]


def test_cursors(histories: Sequence[History]) -> list[Cursor]:
    """The task's questions: same as the training ones (sighting k >= 1, each reported role)."""
    return training_cursors(histories)


def last_seen_probs(schema: Schema, data: Transitions) -> np.ndarray:
    """The last-seen baseline: ``(1 - eps) delta(last) + eps habit`` (habit alone if never seen)."""
    out = data.long.copy()
    has = np.flatnonzero(data.last >= 0)
    out[has] *= LAST_SEEN_EPS
    out[has, data.last[has]] += 1 - LAST_SEEN_EPS
    return out


def own_habit_probs(data: Transitions) -> np.ndarray:
    """The own-habit baseline: ``(n(v) + habit(v)) / (sum n + 1)`` from the object's earlier reports."""
    own = np.zeros_like(data.long) if data.own is None else data.own
    return (own + data.long) / (own.sum(1, keepdims=True) + 1.0)


def evaluate_tracking(world: Any, static: str = "cooccur", temporal: str = "persistence", seed: int = 0,
                      static_config: dict | None = None, report: Callable[[str], None] | None = None,
                      temporal_config: dict | None = None) -> TrackingResult:
    """Run the task on one temporal world (an object with ``schema``, ``name``, ``sample()`` and
    ``predictive(c, observations)``, the exact filter); see the module docstring."""
    t0 = time.perf_counter()
    schema = world.schema
    observations, classes, _ = world.sample()
    by_obj = group_by_object(observations)
    histories = {o: encode_history(schema, obs, o) for o, obs in by_obj.items()}
    train_ids, test_ids = split_objects(list(histories), seed)
    train_obs = [o for i in train_ids for o in by_obj[i]]
    model = create(static, schema, **(static_config or {}))
    model.fit(Dataset.from_observations(schema, train_obs, name=world.name), seed=seed)
    tcls = get_reasoner(temporal)
    tmodel = tcls(schema, **(temporal_config or {})).fit_transitions(
        transitions(schema, training_cursors([histories[i] for i in train_ids]), model))
    t_fit = time.perf_counter() - t0
    cursors = test_cursors([histories[i] for i in test_ids])
    data = transitions(schema, cursors, model)
    t1 = time.perf_counter()
    probs = {"temporal": tmodel.predict_transitions(data)}
    t_pred = time.perf_counter() - t1
    probs["last-seen"] = last_seen_probs(schema, data)
    probs["habit"] = data.long
    probs["own"] = own_habit_probs(data)
    probs["filter"] = filter_probs(world, schema, classes, by_obj, cursors)
    res = TrackingResult(world.name, static, temporal)
    res.bins, res.overall = _score(schema, data, probs)
    res.info = {"seed": seed, "train_objects": len(train_ids), "test_objects": len(test_ids),
                "questions": len(cursors), "fit_seconds": t_fit, "predict_seconds": t_pred,
                "temporal_fit": tmodel.fit_info}
    if report:
        report(res.table())
    return res


def filter_probs(world: Any, schema: Schema, classes: dict[str, int], by_obj: dict[str, list],
                 cursors: Sequence[Cursor]) -> np.ndarray:
    """The exact filter's predictive for every cursor (one filter pass per test object)."""
    from linkkb.ontology.histories import parse_time

    out = np.zeros((len(cursors), schema.n_values))
    at: dict[tuple[str, float], dict[int, np.ndarray]] = {}
    for oid in {c.history.object_id for c in cursors}:
        obs = sorted(by_obj[oid], key=lambda o: parse_time(o.time))
        for o, marg in zip(obs[1:], world.predictive(classes[oid], obs)):
            at[(oid, parse_time(o.time))] = marg
    for i, cur in enumerate(cursors):
        role = cur.history.roles[cur.column]
        out[i, schema.role_slice(role)] = at[(cur.history.object_id, cur.at)][role]
    return out


def _score(schema: Schema, data: Transitions, probs: dict[str, np.ndarray]
           ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    mask = role_mask(schema, data.role)
    ranks = {m: realistic_rank(p, data.target, mask) for m, p in probs.items()}
    ptrue = {m: p[np.arange(len(p)), data.target] for m, p in probs.items()}

    def cell(sel: np.ndarray) -> dict[str, Any]:
        out: dict[str, Any] = {"n": int(sel.sum())}
        for m in probs:
            out[m] = {"mrr": float(np.mean(1.0 / ranks[m][sel])) if sel.any() else float("nan"),
                      "nll": nll(ptrue[m][sel])}
        return out

    bins = [{"bin": name, "lo": lo, "hi": hi, **cell((data.gap_seen >= lo) & (data.gap_seen < hi))}
            for lo, hi, name in BINS]
    return bins, cell(np.ones(len(data), dtype=bool))
