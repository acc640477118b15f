"""Temporal versions of the generated worlds (:mod:`family`), with an exact filter.

Why: defaults chosen on the household world need not carry over; the DEV and TEST families give
the ``object-tracking`` task worlds nobody tuned. The static world is unchanged: its objects are
drawn by :meth:`World.draw_object`, and each object's situation then evolves in time like the
temporal household world (:mod:`temporal`):

- the latent state ``S(t)`` jumps at rate ``q_c`` (per class) with the kernel
  ``(1 - CYCLE) P(S | c, z) + CYCLE next(s)`` (``next``: the following state, cyclically);
- every situation group is redrawn from its static table given the new state on a jump, and on its
  own clock at rate ``lambda_g`` (drawn per group, log-uniform between 1/30 min and 1/2 days);
  an interaction group's true values ``(x1, x2, child)`` are one group;
- a multi-valued situation role is drawn afresh at every sighting given ``S`` (it has no memory);
- every sighting reports every role through the world's own label-noise and missing channels,
  so object-level roles (the class too) can be reported inconsistently.

The exact filter marginalises the object's hidden type ``(c, z)``: for each type with a non-negligible
posterior it runs :class:`temporal.ExactFilter` (which also accumulates the evidence of the situation
reports) and weights its predictive by ``P(c) P(z | c) L_object(c, z) P(situation reports | c, z)``,
where ``L_object`` sums each object-level group over its fixed true values, multiplying the noise
channel of every sighting's report. Types whose posterior falls below ``PRUNE`` of the best are
dropped (the only approximation, far below the metrics' resolution).

Personal habits (``habits=True``, :mod:`habits`): the first situation group is the habit group;
each object draws a home value of it and a stickiness, and each type's filter is the exact mixture
over the object's possible habits (:class:`habits.HabitFilter`). Off by default: the habit-free
worlds are drawn exactly as before.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ..types import Observation
from .family import World
from .habits import STREAM, HabitFilter, Habits, habit_table
from .temporal import (ACTIVITY_RATE, CYCLE, GAP_MAX, GAP_MIN, HOUR, START, ExactFilter, Group, HubModel,
                       iso_time, stationary_distribution, parse_seconds, reports_of)

PRUNE = 1e-10


class TemporalFamily:
    """The temporal version of one generated world (see the module docstring)."""

    def __init__(self, world: World, habits: bool = False) -> None:
        self.world = world
        self.schema = world.schema
        sh = world.shape
        rng = np.random.default_rng([world.seed, 0x7135])
        self.rate = ACTIVITY_RATE * np.exp(rng.normal(0.0, 0.3, sh.n_classes))
        nxt = np.eye(sh.n_states)[(np.arange(sh.n_states) + 1) % sh.n_states]
        self.jump = (1 - CYCLE) * world.p_s[:, :, None, :] + CYCLE * nxt          # [c, z, s, s']
        self.stationary = np.array([[stationary_distribution(j) for j in row] for row in self.jump])
        self.groups: list[Group] = []
        self.multi: list[int] = []
        for g in world.groups:
            if g.level != "situation":
                continue
            if g.kind == "multi":
                self.multi.append(g.roles[0])
                continue
            rate = 1.0 / math.exp(rng.uniform(math.log(0.5 * HOUR), math.log(48 * HOUR)))
            self.groups.append(self._group(g, rate))
        self.noise = {r: world.noise_matrix(r) for r in range(len(world.roles))}
        self.habit = Habits.draw(world.seed, sh.n_classes) if habits and self.groups else None
        self.object_habits: dict[str, tuple[int, float]] = {}      # object id -> (home, rho), by sample()

    @property
    def name(self) -> str:
        return f"{self.world.name}-temporal{'-habits' * (self.habit is not None)}"

    def habit_marginal(self, c: int, z: int) -> np.ndarray:
        """The long-run distribution of type ``(c, z)``'s habit group (the first situation group)."""
        return self.stationary[c, z] @ self.groups[0].prior[c]

    def _group(self, g: Any, rate: float) -> Group:
        w = self.world
        if g.kind == "base":
            (r,) = g.roles
            return Group(w.roles[r].name, rate, w.table[r], (r,), (np.arange(w.roles[r].n_values),))
        *parents, child = g.roles
        k1 = w.roles[parents[0]].n_values
        k2 = w.roles[parents[1]].n_values if len(parents) > 1 else 1
        kc = w.roles[child].n_values
        p1 = w.table[parents[0]]                                                  # [c, s, k1]
        p2 = w.table[parents[1]] if len(parents) > 1 else np.ones(p1.shape[:2] + (1,))
        ch = w.table[child]                                                       # [s, k1, k2, kc]
        joint = p1[..., :, None, None] * p2[..., None, :, None] * ch[None]       # [c, s, k1, k2, kc]
        x = np.arange(k1 * k2 * kc)
        maps = (x // (k2 * kc),) + (((x // kc) % k2),) * (len(parents) > 1) + (x % kc,)
        return Group(w.roles[child].name, rate, joint.reshape(joint.shape[:2] + (-1,)), tuple(g.roles), maps)

    # ---- sampling ---------------------------------------------------------------------------------
    def sample(self) -> tuple[list[Observation], dict[str, int], list[dict]]:
        """Time-stamped sightings of every object, each object's class, and the true states."""
        w, sh = self.world, self.world.shape
        rng = np.random.default_rng([w.seed, 0xD1CE])
        classes = rng.permutation(np.repeat(np.arange(sh.n_classes), sh.objects_per_class))
        out, cls, truth = [], {}, []
        own = np.random.default_rng([w.seed, STREAM, 1])
        for oid, c in enumerate(classes):
            obj = w.draw_object(rng, int(c))
            cls[str(oid)] = int(c)
            n = int(np.clip(rng.poisson(1.5 * sh.instances_per_object), 4, 40))
            tables = [g.prior[c] for g in self.groups]
            if self.habit is not None:
                habit = self.habit.draw_object(own, int(c), self.habit_marginal(int(c), obj["_z"]))
                self.object_habits[str(oid)] = habit
                tables[0] = habit_table(tables[0], *habit)
            for k, (t, state) in enumerate(self._trajectory(rng, int(c), obj["_z"], n, tables)):
                pairs = self.world.report_pairs(rng, {**obj, **state})
                out.append(Observation(tuple(pairs), str(oid), f"{oid}-{k}", iso_time(t), self.name))
                truth.append(state)
        return out, cls, truth

    def _trajectory(self, rng: np.random.Generator, c: int, z: int, n: int,
                    tables: list[np.ndarray]) -> list[tuple[float, dict]]:
        """Simulate the object's state at ``n`` sighting times (``tables``: each group's ``[s, x]``)."""

        def draw(i: int) -> int:
            return int(rng.choice(tables[i].shape[-1], p=tables[i][s]))

        gaps = np.exp(rng.uniform(math.log(GAP_MIN), math.log(GAP_MAX), n - 1))
        times = START + rng.uniform(0, 48 * HOUR) + np.concatenate([[0.0], np.cumsum(gaps)])
        ns = self.world.shape.n_states
        s = int(rng.choice(ns, p=self.stationary[c, z]))
        x = [draw(i) for i in range(len(self.groups))]
        rates = np.array([self.rate[c]] + [g.rate for g in self.groups])
        now, out = times[0], []
        for tk in times:
            while True:
                dt = rng.exponential(1.0 / rates.sum())
                if now + dt > tk:
                    now = tk
                    break
                now += dt
                e = int(rng.choice(len(rates), p=rates / rates.sum()))
                if e == 0:
                    s = int(rng.choice(ns, p=self.jump[c, z, s]))
                    x = [draw(i) for i in range(len(self.groups))]
                else:
                    x[e - 1] = draw(e - 1)
            state: dict = {"_s": s}
            for g, xi in zip(self.groups, x):
                for r, m in zip(g.roles, g.maps):
                    state[r] = int(m[xi])
            for r in self.multi:
                state[r] = _nonempty(rng, self.world.table[r][c, s])
            out.append((float(tk), state))
        return out

    # ---- the exact filter -------------------------------------------------------------------------
    def hub(self, c: int, z: int) -> HubModel:
        """The filter's model of an object of class ``c`` and subtype ``z``."""
        table = self.world.table

        def instant(reports: dict) -> np.ndarray:
            lik = np.ones(self.world.shape.n_states)
            for r in self.multi:
                if r in reports:
                    lik = lik * _set_probability(table[r][c], reports[r])
            return lik

        return HubModel(self.stationary[c, z], float(self.rate[c]), self.jump[c, z], self.groups,
                        [g.prior[c] for g in self.groups], self.noise, instant if self.multi else None)

    def _filter(self, c: int, z: int) -> Any:
        """A fresh exact filter of type ``(c, z)`` (with habits: the mixture over them)."""
        if self.habit is None:
            return ExactFilter(self.hub(c, z))
        return HabitFilter(self.hub(c, z), 0, *self.habit.hypotheses(c, self.habit_marginal(c, z)))

    def predictive(self, c: int, observations: Sequence[Observation]) -> list[dict[int, np.ndarray]]:
        """The exact predictive before each sighting after the first (``c`` is not used: the type is
        inferred from the reports, as a robot must)."""
        w, sh = self.world, self.world.shape
        reports = [reports_of(self.schema, o) for o in observations]
        times = [parse_seconds(o.time) for o in observations]
        hubs = [(ci, zi) for ci in range(sh.n_classes) for zi in range(sh.n_subtypes) if w.p_z[ci, zi] > 0]
        log_prior = {h: math.log(w.p_c[h[0]] * w.p_z[h]) for h in hubs}
        filters = {h: self._filter(*h) for h in hubs}
        obj = ObjectEvidence(w)
        out: list[dict[int, np.ndarray]] = []
        for k, (t, rep) in enumerate(zip(times, reports)):
            if k:
                for f in filters.values():
                    f.predict(t)
                lw = {h: log_prior[h] + obj.log_likelihood(h) + f.log_evidence for h, f in filters.items()}
                top = max(lw.values())
                total: dict[int, np.ndarray] = {}
                norm = sum(math.exp(v - top) for v in lw.values())
                for h, f in filters.items():
                    wt = math.exp(lw[h] - top) / norm
                    for r, p in f.marginals().items():
                        total[r] = total.get(r, 0.0) + wt * p
                out.append(total)
            else:
                for f in filters.values():
                    f.now = t
            for f in filters.values():
                f.update(rep, rep)
            obj.update(rep)
            lw = {h: log_prior[h] + obj.log_likelihood(h) + f.log_evidence for h, f in filters.items()}
            top = max(lw.values())
            filters = {h: f for h, f in filters.items() if lw[h] - top > math.log(PRUNE)}
        return out


class ObjectEvidence:
    """``log L_object(c, z)`` of the reports so far: each object-level group summed over its fixed
    true values, each sighting's report multiplying its noise channel."""

    def __init__(self, world: World) -> None:
        self.w = world
        sh = world.shape
        self.acc: dict[int, np.ndarray] = {}          # group index -> [c, z, x...] unnormalised
        self.fixed = np.zeros((sh.n_classes, sh.n_subtypes))     # class reports and multi-valued sets
        self.multi_seen: set[int] = set()
        for i, g in enumerate(world.groups):
            if g.level != "object" or g.kind in ("class", "multi"):
                continue
            if g.kind == "base":
                self.acc[i] = world.table[g.roles[0]].copy()                     # [c, z, v]
            else:
                *par, child = g.roles
                p1 = world.table[par[0]]
                p2 = world.table[par[1]] if len(par) > 1 else np.ones(p1.shape[:2] + (1,))
                ch = world.table[child][:, None]                                  # [c, 1, k1, k2, kc]
                self.acc[i] = p1[..., :, None, None] * p2[..., None, :, None] * ch

    def update(self, rep: dict[int, Any]) -> None:
        w = self.w
        for i, g in enumerate(w.groups):
            if g.level != "object":
                continue
            if g.kind == "class":
                if 0 in rep:
                    self.fixed += np.log(np.maximum(w.noise_matrix(0)[:, rep[0]], 1e-300))[:, None]
            elif g.kind == "multi":
                r = g.roles[0]
                if r in rep and r not in self.multi_seen:         # noise-free: the same set every time
                    self.multi_seen.add(r)
                    self.fixed += np.log(np.maximum(_set_probability(w.table[r], rep[r]), 1e-300))
            else:
                a = self.acc[i]
                axes = [2] if g.kind == "base" else [2] + [3] * (len(g.roles) == 3) + [4]
                for axis, r in zip(axes, g.roles):
                    if r in rep:
                        col = w.noise_matrix(r)[:, rep[r]]
                        shape = [1] * a.ndim
                        shape[axis] = len(col)
                        a = a * col.reshape(shape)
                scale = a.reshape(a.shape[:2] + (-1,)).sum(-1, keepdims=True)
                self.fixed += np.log(np.maximum(scale[..., 0], 1e-300))
                self.acc[i] = a / np.maximum(scale.reshape(scale.shape[:2] + (1,) * (a.ndim - 2)), 1e-300)

    def log_likelihood(self, hub: tuple[int, int]) -> float:
        return float(self.fixed[hub])


def _set_probability(p: np.ndarray, values: Sequence[int]) -> np.ndarray:
    """P(exactly this non-empty set | hub) under independent Bernoullis ``p[..., v]`` conditioned on
    at least one present."""
    present = np.zeros(p.shape[-1], dtype=bool)
    present[list(values)] = True
    logp = np.where(present, np.log(np.maximum(p, 1e-300)), np.log(np.maximum(1 - p, 1e-300))).sum(-1)
    nonempty = 1.0 - np.exp(np.log(np.maximum(1 - p, 1e-300)).sum(-1))
    return np.exp(logp) / np.maximum(nonempty, 1e-300)


def _nonempty(rng: np.random.Generator, p: np.ndarray) -> tuple[int, ...]:
    while True:
        hit = np.flatnonzero(rng.random(len(p)) < p)
        if len(hit):
            return tuple(int(v) for v in hit)


def temporal_family(name: str, habits: bool = False) -> list[TemporalFamily]:
    """The temporal versions of a family's worlds (``dev`` or ``test``)."""
    from .family import family

    return [TemporalFamily(w, habits) for w in family(name)]
