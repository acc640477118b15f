"""Temporal worlds: objects that move through their situations in time, with an exact filter.

Why: a robot asks "where is *this* cup now?" about an object it saw before. To measure how well a
learned model of persistence and change answers that, the world must have time in it, and the best
possible answer must be computable. This module adds time to the household world
(:mod:`household`) without changing its static output: the objects are drawn by the static
generator, and each object's situation then evolves as a continuous-time Markov process that is
observed at random times with noise.

The process (per object of class ``c``)
---------------------------------------
The latent activity ``A(t)`` (stored, in_use, being_washed, ...) is a Markov jump process with rate
``q_c`` and jump kernel ``J_c = (1 - CYCLE) 1 pi_c^T + CYCLE P_next`` where ``pi_c`` is the static
world's ``P(activity | c)`` and ``P_next`` follows the household cycle (in use -> waiting dirty ->
being washed -> drying -> stored -> in use; chilled and packed -> in use), skipping activities the
class (almost) never has. On every jump all situation *groups* are drawn afresh from the static
tables given the new activity. Between jumps each group ``g`` also refreshes on its own clock, at rate
``lambda_g`` (its own time scale), from the same table ``P_g(x | c, A)``. The groups are

    place        the joint (room, location): P(room | c, a) P(location | c, room, a)
    temperature, fullness (containers only), dampness, cleanliness

so at any instant, given ``A(t)``, the groups are independent draws from the static world's tables:
the static joint given the activity is kept, only the activity's marginal may differ.

Sightings: each object is seen ``SIGHTINGS`` times on average, with log-uniform gaps between
``GAP_MIN`` and ``GAP_MAX`` seconds. A sighting reports the object's immutable pairs exactly (the
static world's object) and each mutable role with probability ``1 - MISSING``, through label noise
(the true value with probability ``1 - NOISE``, else a uniform value of the role).

The exact filter
----------------
Given the object's class and its sightings before ``t``, the posterior of the state at ``t`` is an
exact mixture of product forms. Component ``j`` of the belief is "A has not jumped since sighting
``j``" (plus one *fresh* component: "A jumped since the last sighting", in which every group is a
fresh draw ``P_g(. | a)``). Over a gap ``d``, with ``s = exp(-q d)`` and ``K = expm(q (J - I) d)``:

    w_j(a) <- s w_j(a);   f_jg(a, .) <- e^{-lambda_g d} f_jg(a, .) + (1 - e^{-lambda_g d}) P_g(. | a)
    w_fresh(a') <- sum_a m(a) (K[a, a'] - [a = a'] s),   m(a) = sum_j w_j(a)

and a sighting with likelihood ``L_g(x)`` per group multiplies: ``f_jg <- f_jg L_g / z_jg``,
``w_j <- w_j prod_g z_jg`` with ``z_jg(a) = sum_x f_jg(a, x) L_g(x)``. The predictive of a reported
value is the posterior of the true value times the noise channel. This is the ``bayes``-like ceiling
of the ``object-tracking`` task.

Personal habits (``habits=True``, :mod:`habits`): each object also has a home place and a
stickiness; its place is redrawn from ``rho [x = home] + (1 - rho) P(x | c, a)``, and the exact
filter becomes an exact mixture over the object's possible habits. Off by default: the habit-free
world is drawn exactly as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..schema import Schema
from ..types import Observation
from .habits import STREAM, HabitFilter, Habits, habit_table
from .household import ACTIVITIES, HouseholdWorld, bin_index
from .markov import expm

GENERATOR_VERSION = "1.0"
START = 1_798_761_600.0          # 2027-01-01T00:00:00Z: the worlds' clock starts here
HOUR = 3600.0
ACTIVITY_RATE = 1.0 / (8 * HOUR)   # mean of q_c (each class draws its own around it)
GROUP_RATES = {"place": 1.0 / (3 * HOUR), "temperature": 1.0 / HOUR, "fullness": 1.0 / (4 * HOUR),
               "dampness": 1.0 / (2 * HOUR), "cleanliness": 1.0 / (24 * HOUR)}
CYCLE = 0.5                     # weight of the household cycle in the jump kernel
NEXT = {"in_use": "waiting_dirty", "waiting_dirty": "being_washed", "being_washed": "drying",
        "drying": "stored", "stored": "in_use", "chilled": "in_use", "packed": "in_use"}
MIN_SUPPORT = 0.02              # the cycle skips activities a class has with less than this prior
SIGHTINGS = 24                  # mean sightings per object
GAP_MIN, GAP_MAX = 120.0, 4 * 24 * HOUR
NOISE = 0.05
MISSING = 0.1


@dataclass
class Group:
    """A situation group: its flat true-value space ``x``, its prior ``P_g(x | c, a)`` per class
    (``prior[c]`` is ``[a, x]``), its refresh rate, and for each of its roles the map ``x -> value``."""

    name: str
    rate: float
    prior: np.ndarray                   # [c, a, x]
    roles: tuple[int, ...]              # role ids
    maps: tuple[np.ndarray, ...]        # per role: x -> value index within the role


@dataclass
class TemporalHousehold:
    """The temporal household world (see the module docstring); deterministic from ``seed``."""

    seed: int = 0
    n_objects: int = 98
    cycle: float = CYCLE
    sightings: int = SIGHTINGS
    base: HouseholdWorld = field(default_factory=HouseholdWorld)
    habits: bool = False

    def __post_init__(self) -> None:
        w = self.base
        self.schema: Schema = w.schema
        rng = np.random.default_rng([self.seed, 0x7135])
        self.rate = ACTIVITY_RATE * np.exp(rng.normal(0.0, 0.3, w.nc))           # q_c
        self.jump = np.stack([self._kernel(c) for c in range(w.nc)])              # [c, a, a']
        self.stationary = np.stack([stationary_distribution(j) for j in self.jump])           # [c, a]
        self.groups = self._groups()
        sizes = {r: len(self.schema.roles[r].values) for g in self.groups for r in g.roles}
        self.noise = {r: (1 - NOISE) * np.eye(k) + NOISE / k for r, k in sizes.items()}
        self.habit = Habits.draw(self.seed, w.nc) if self.habits else None
        self.object_habits: dict[str, tuple[int, float]] = {}      # object id -> (home, rho), by sample()

    @property
    def name(self) -> str:
        return f"household-temporal{'-habits' * self.habits}-{self.seed}"

    def place_marginal(self, c: int) -> np.ndarray:
        """The long-run distribution of class ``c``'s place (the habit group), ``sum_a pi(a) P(x | a)``."""
        return self.stationary[c] @ self.groups[0].prior[c]

    def _kernel(self, c: int) -> np.ndarray:
        pi = self.base.p_activity[c]
        nxt = np.zeros((len(ACTIVITIES), len(ACTIVITIES)))
        for a, name in enumerate(ACTIVITIES):
            b = ACTIVITIES.index(NEXT[name])
            while pi[b] < MIN_SUPPORT and b != a:
                b = ACTIVITIES.index(NEXT[ACTIVITIES[b]])
            nxt[a, b] = 1.0
        return (1 - self.cycle) * pi[None, :] + self.cycle * nxt

    def _groups(self) -> list[Group]:
        w, s = self.base, self.schema
        nl = len(w.values["location"])
        joint = w.p_room[..., None] * w.p_location.transpose(0, 2, 1, 3)          # [c, a, r, l]
        place = joint.reshape(w.nc, len(ACTIVITIES), -1)
        x = np.arange(place.shape[-1])
        out = [Group("place", GROUP_RATES["place"], place, (s.role_id("room"), s.role_id("location")),
                     (x // nl, x % nl))]
        for role in ("temperature", "fullness", "dampness", "cleanliness"):
            p = getattr(w, f"p_{role}")
            out.append(Group(role, GROUP_RATES[role], p, (s.role_id(role),), (np.arange(p.shape[-1]),)))
        return out

    def has_group(self, g: Group, c: int) -> bool:
        """Whether objects of class ``c`` have group ``g`` (fullness: containers only)."""
        return bool(g.prior[c].sum() > 0)

    # ---- sampling ---------------------------------------------------------------------------------
    def sample(self) -> tuple[list[Observation], dict[str, int], list[dict]]:
        """The sightings of every object (time-stamped observations), each object's class index,
        and the true state at every sighting (for tests)."""
        w = self.base
        rng = np.random.default_rng([self.seed, 0xD1CE])
        objects, counts, _ = w.draw(self.seed, self.n_objects, 8 * self.n_objects)
        edges = w.bin_edges(objects, counts)
        out, classes, truth = [], {}, []
        own = np.random.default_rng([self.seed, STREAM, 1])
        for oid, obj in enumerate(objects):
            bins = {r: bin_index(obj.readings[r], edges[r]) for r in ("price", "weight", "size")}
            fixed = [(r, v) for r, v in w.pairs(obj, {}, bins)]
            classes[str(oid)] = obj.c
            n = max(2, int(rng.poisson(self.sightings)))
            t = START + rng.uniform(0, 2 * 24 * HOUR)
            tables = {g.name: g.prior[obj.c] for g in self.groups}
            if self.habit is not None:
                home, rho = self.object_habits[str(oid)] = self.habit.draw_object(own, obj.c, self.place_marginal(obj.c))
                tables["place"] = habit_table(tables["place"], home, rho)
            for k, (tk, state) in enumerate(self._trajectory(rng, obj.c, t, n, tables)):
                pairs = fixed + self._report(rng, state)
                out.append(Observation.make(pairs, oid, f"{oid}-{k}", time=iso_time(tk), source=self.name))
                truth.append(state)
        return out, classes, truth

    def _trajectory(self, rng: np.random.Generator, c: int, t: float, n: int,
                    tables: dict[str, np.ndarray]) -> list[tuple[float, dict]]:
        """Simulate the jump process and read its state at ``n`` sighting times from ``t`` on
        (``tables``: each group's ``[a, x]`` table for this object)."""
        gaps = np.exp(rng.uniform(math.log(GAP_MIN), math.log(GAP_MAX), n - 1))
        times = t + np.concatenate([[0.0], np.cumsum(gaps)])
        groups = [g for g in self.groups if self.has_group(g, c)]
        a = int(rng.choice(len(ACTIVITIES), p=self.stationary[c]))
        x = {g.name: int(rng.choice(g.prior.shape[-1], p=tables[g.name][a])) for g in groups}
        now, out = times[0], []
        rates = np.array([self.rate[c]] + [g.rate for g in groups])
        for tk in times:
            while True:                                     # competing exponential clocks
                dt = rng.exponential(1.0 / rates.sum())
                if now + dt > tk:
                    now = tk        # memoryless: restarting the clocks at tk is exact
                    break
                now += dt
                e = int(rng.choice(len(rates), p=rates / rates.sum()))
                if e == 0:
                    a = int(rng.choice(len(ACTIVITIES), p=self.jump[c, a]))
                    x = {g.name: int(rng.choice(g.prior.shape[-1], p=tables[g.name][a])) for g in groups}
                else:
                    g = groups[e - 1]
                    x[g.name] = int(rng.choice(g.prior.shape[-1], p=tables[g.name][a]))
            out.append((float(tk), {"activity": a, **x}))
        return out

    def _report(self, rng: np.random.Generator, state: dict) -> list[tuple[str, str]]:
        pairs = []
        for g in self.groups:
            if g.name not in state:
                continue
            for r, m in zip(g.roles, g.maps):
                if rng.random() < MISSING:
                    continue
                role = self.schema.roles[r]
                v = int(m[state[g.name]])
                if rng.random() < NOISE:
                    v = int(rng.integers(len(role.values)))
                pairs.append((role.name, role.values[v]))
        return pairs

    # ---- the exact filter -------------------------------------------------------------------------
    def hub(self, c: int) -> HubModel:
        """The filter's model of an object of class ``c``."""
        groups = [g for g in self.groups if self.has_group(g, c)]
        return HubModel(self.stationary[c], float(self.rate[c]), self.jump[c], groups,
                        [g.prior[c] for g in groups], self.noise)

    def filter(self, c: int, times: Sequence[float], reports: Sequence[dict[int, int]],
               queries: Sequence[float] = (), observations: Sequence[Observation] = ()
               ) -> list[dict[int, np.ndarray]]:
        """Run the exact filter over sightings ``(times[k], reports[k])`` (role id -> value index).
        Returns, for each sighting after the first, the predictive of each tracked role's reported
        value at that time given the sightings before it; then one for each extra query time.
        With habits, the filter is the exact mixture over the object's possible habits."""
        belief = None
        if self.habit is not None:
            belief = HabitFilter(self.hub(c), 0, *self.habit.hypotheses(c, self.place_marginal(c)))
        return run_filter(self.hub(c), times, reports, queries, belief=belief)[0]

    def predictive(self, c: int, observations: Sequence[Observation]) -> list[dict[int, np.ndarray]]:
        """The exact predictive before each sighting after the first of one object (its
        observations in time order), from the reports of its tracked roles."""
        times = [parse_seconds(o.time) for o in observations]
        return self.filter(c, times, [reports_of(self.schema, o) for o in observations])


@dataclass
class HubModel:
    """Everything the exact filter needs for one object type (household: a class; families: a class
    and subtype): the activity chain and the situation groups with their priors ``[a, x]``."""

    stationary: np.ndarray                      # [a]
    rate: float                                 # q
    jump: np.ndarray                            # [a, a']
    groups: list[Group]                         # only the groups the hub has
    priors: list[np.ndarray]                    # [a, x] per group
    noise: dict[int, np.ndarray]                # role id -> [true, reported]
    instant: Any = None                         # reports -> [a] likelihood of roles redrawn every sighting

    def likelihood(self, i: int, reported: dict[int, int]) -> np.ndarray:
        """``L_g(x)`` of group ``i``: probability of the reported values (role id -> value index)."""
        g = self.groups[i]
        lik = np.ones(self.priors[i].shape[-1])
        for r, m in zip(g.roles, g.maps):
            if r in reported:
                lik = lik * self.noise[r][m, reported[r]]
        return lik


class ExactFilter:
    """The belief of one object's state as a mixture of product forms (see the module docstring).
    ``log_evidence`` accumulates ``log P(situation reports so far)``."""

    def __init__(self, hub: HubModel) -> None:
        self.hub = hub
        self.w = hub.stationary[None, :].copy()                          # [j, a]; row 0 fresh
        self.f = [p[None].copy() for p in hub.priors]                    # [j, a, x]
        self.gen = hub.rate * (hub.jump - np.eye(len(hub.stationary)))
        self.now, self.log_evidence = 0.0, 0.0

    def copy(self) -> "ExactFilter":
        out = ExactFilter.__new__(ExactFilter)
        out.__dict__.update(self.__dict__)
        out.w, out.f = self.w.copy(), [f.copy() for f in self.f]
        return out

    def predict(self, t: float) -> None:
        d = max(0.0, t - self.now)
        self.now = t
        s = math.exp(-self.hub.rate * d)
        m = self.w.sum(0)
        fresh = np.maximum(m @ expm(self.gen * d) - m * s, 0.0)
        self.w = np.concatenate([fresh[None], self.w * s])
        for i, (g, p) in enumerate(zip(self.hub.groups, self.hub.priors)):
            keep = math.exp(-g.rate * d)
            self.f[i] = np.concatenate([p[None], keep * self.f[i] + (1 - keep) * p[None]])
        alive = self.w.sum(1) > 1e-14 * self.w.sum()
        self.w = self.w[alive]
        self.f = [f[alive] for f in self.f]

    def update(self, reported: dict[int, int], extra: Any = None) -> None:
        """Condition on one sighting's reports (``extra``: passed to ``hub.instant``)."""
        for i in range(len(self.hub.groups)):
            lik = self.hub.likelihood(i, reported)
            z = self.f[i] @ lik                                          # [j, a]
            self.f[i] = self.f[i] * lik / np.maximum(z[..., None], 1e-300)
            self.w = self.w * z
        if self.hub.instant is not None:
            self.w = self.w * self.hub.instant(extra)[None, :]
        total = float(self.w.sum())
        self.log_evidence += math.log(max(total, 1e-300))
        self.w = self.w / max(total, 1e-300)

    def marginals(self) -> dict[int, np.ndarray]:
        """Role id -> predictive over the role's reported values."""
        out = {}
        for g, f in zip(self.hub.groups, self.f):
            px = np.einsum("ja,jax->x", self.w, f)
            for r, m in zip(g.roles, g.maps):
                true = np.bincount(m, weights=px, minlength=self.hub.noise[r].shape[0])
                out[r] = true @ self.hub.noise[r]
        return out


def run_filter(hub: HubModel, times: Sequence[float], reports: Sequence[dict[int, int]],
               queries: Sequence[float] = (), extras: Sequence[Any] | None = None, belief: Any = None
               ) -> tuple[list[dict[int, np.ndarray]], list[float]]:
    """The predictive before each sighting after the first (then at each query time), and the log
    evidence of the sightings before each of those answers. ``belief``: the filter to start from
    (default a fresh :class:`ExactFilter` of ``hub``)."""
    f = ExactFilter(hub) if belief is None else belief
    out: list[dict[int, np.ndarray]] = []
    logz: list[float] = []
    for k, (t, rep) in enumerate(zip(times, reports)):
        if k:
            f.predict(t)
            out.append(f.marginals())
            logz.append(f.log_evidence)
        else:
            f.now = t
        f.update(rep, extras[k] if extras is not None else None)
    for t in queries:
        f2 = f.copy()
        f2.predict(t)
        out.append(f2.marginals())
        logz.append(f.log_evidence)
    return out, logz


def stationary_distribution(j: np.ndarray) -> np.ndarray:
    """The stationary distribution of a row-stochastic matrix (power iteration; J mixes fast)."""
    p = np.full(len(j), 1.0 / len(j))
    for _ in range(500):
        p = p @ j
    return p / p.sum()


def reports_of(schema: Schema, obs: Observation) -> dict[int, Any]:
    """Role id -> reported value index (a tuple of indices for a multi-valued role)."""
    out: dict[int, Any] = {}
    for role, value in obs.pairs:
        r = schema.role_id(role)
        j = schema.roles[r].values.index(value)
        if schema.roles[r].multi_valued:
            out[r] = tuple(sorted(set(out.get(r, ())) | {j}))
        else:
            out[r] = j
    return out


def parse_seconds(text: str | None) -> float:
    """Seconds since the epoch of a world's ISO time (``...Z``)."""
    from datetime import datetime

    return datetime.fromisoformat(str(text).replace("Z", "+00:00")).timestamp()


def iso_time(t: float) -> str:
    from datetime import datetime, timezone

    return datetime.fromtimestamp(t, tz=timezone.utc).isoformat(timespec="seconds").replace("+00:00", "Z")


def generate(seed: int = 0, n_objects: int = 98, habits: bool = False) -> list[Observation]:
    """The temporal household world's time-stamped sightings."""
    return TemporalHousehold(seed, n_objects, habits=habits).sample()[0]
