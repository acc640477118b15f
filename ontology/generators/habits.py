"""Personal habits for the temporal worlds: objects with a place of their own, and an exact filter.

Why: a real object has habits its class does not explain (my mug lives on my desk). A model of
object memory should use an object's own history when the data shows habits and ignore it when it
does not; the temporal worlds (:mod:`temporal`, :mod:`temporal_family`) test both only when some of
their objects have habits. This module is the option ``habits=True`` of both worlds; without it
they are drawn exactly as before (the same random streams, byte-identical sightings).

The construction
----------------
One situation group of the world is the *habit group* (household: the place, the joint
``(room, location)``; a generated world: its first situation group). Each object of class ``c``
(hub ``h``: household class, family class and subtype) draws, from its own random stream,

- a stickiness ``rho`` from ``RHO_LEVELS`` with per-class weights ``W_c ~ Dirichlet(CONCENTRATION)``
  (drawn once per class: some classes are mostly habit-free, some mostly habitual; ``rho = 0``: no
  habits);
- a *home* ``x*`` of the habit group from ``H_h(x)``, the hub's long-run distribution of the group
  ``sum_a pi(a) P(x | a)`` restricted to its most probable values (at most ``MAX_HOMES``, covering
  ``HOME_MASS``) and renormalised.

Whenever the habit group is drawn (at the start, on a jump of the activity, on its own clock) it is
the home with probability ``rho``, else the class table's draw: the object's table is
``P_rho,x*(x | a) = rho [x = x*] + (1 - rho) P(x | a)``. Everything else is unchanged.

The exact filter
----------------
Given ``(rho, x*)`` the object is a temporal-world object whose habit group has the table
``P_rho,x*``, so :class:`temporal.ExactFilter`'s product form is exact for it. ``(rho, x*)`` is a
fixed latent of the object, so the exact posterior is the mixture over the hypotheses (``rho = 0``
once, every nonzero level with every home), each weighted by its prior ``W_c(rho) H_h(x*)`` times
the evidence of the sightings under it. :class:`HabitFilter` runs all hypotheses at once: the belief
weights ``w[k, j, a]`` and the habit group's posteriors ``f[k, j, a, x]`` get a hypothesis axis
``k``; the other groups' posteriors do not depend on the hypothesis (they are products of their own
likelihoods since the component's jump) and are shared. The predictive is the weighted sum over the
hypotheses; no hypothesis is pruned, so nothing is approximated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .markov import expm

RHO_LEVELS = np.array([0.0, 0.5, 0.85])     # stickiness levels: none, some, strong
CONCENTRATION = np.ones(len(RHO_LEVELS))    # Dirichlet concentration of each class's level weights
MAX_HOMES = 8
HOME_MASS = 0.9
STREAM = 0x4AB1                            # the habits' own random stream (keeps the rest unchanged)


def home_distribution(marginal: np.ndarray) -> np.ndarray:
    """``H(x)``: the most probable values of ``marginal`` (at most ``MAX_HOMES``, the fewest that
    cover ``HOME_MASS``), renormalised; zero elsewhere."""
    order = np.argsort(-marginal, kind="stable")
    keep = int(np.searchsorted(np.cumsum(marginal[order]), HOME_MASS * marginal.sum())) + 1
    top = order[:min(keep, MAX_HOMES)]
    out = np.zeros_like(marginal, dtype=np.float64)
    out[top] = marginal[top]
    return out / out.sum()


@dataclass
class Habits:
    """Each class's weights over ``RHO_LEVELS`` (``[c, level]``), drawn from the world's seed."""

    weights: np.ndarray

    @classmethod
    def draw(cls, seed: int, n_classes: int) -> "Habits":
        rng = np.random.default_rng([seed, STREAM])
        return cls(rng.dirichlet(CONCENTRATION, n_classes))

    def draw_object(self, rng: np.random.Generator, c: int, marginal: np.ndarray) -> tuple[int, float]:
        """One object's ``(home, rho)``; ``home`` is ``-1`` when ``rho`` is 0."""
        level = int(rng.choice(len(RHO_LEVELS), p=self.weights[c]))
        homes = home_distribution(marginal)
        home = int(rng.choice(len(homes), p=homes))
        return (home, float(RHO_LEVELS[level])) if level else (-1, 0.0)

    def hypotheses(self, c: int, marginal: np.ndarray) -> tuple[list[tuple[int, float]], np.ndarray]:
        """Every ``(home, rho)`` an object of class ``c`` can have, and their prior probabilities."""
        homes = home_distribution(marginal)
        out, prior = [(-1, 0.0)], [self.weights[c, 0]]
        for level in range(1, len(RHO_LEVELS)):
            for x in np.flatnonzero(homes):
                out.append((int(x), float(RHO_LEVELS[level])))
                prior.append(self.weights[c, level] * homes[x])
        return out, np.asarray(prior)


def habit_table(prior: np.ndarray, home: int, rho: float) -> np.ndarray:
    """``P_rho,x*(x | a)`` from the class table ``prior[a, x]``."""
    out = (1.0 - rho) * prior
    if home >= 0:
        out[:, home] += rho
    return out


class HabitFilter:
    """The exact filter of an object with unknown habits (module docstring): the interface of
    :class:`temporal.ExactFilter` (``predict``, ``update``, ``marginals``, ``log_evidence``)."""

    def __init__(self, hub: Any, group: int, hypotheses: list[tuple[int, float]], prior: np.ndarray) -> None:
        self.hub, self.group = hub, group
        self.tables = np.stack([habit_table(hub.priors[group], h, r) for h, r in hypotheses])  # [k, a, x]
        self.w = (prior / prior.sum())[:, None, None] * hub.stationary[None, None, :]           # [k, j, a]
        self.f = [p[None].copy() for p in hub.priors]                                           # [j, a, x]
        self.f[group] = self.tables[:, None].copy()                                             # [k, j, a, x]
        self.gen = hub.rate * (hub.jump - np.eye(len(hub.stationary)))
        self.now, self.log_evidence = 0.0, 0.0

    def copy(self) -> "HabitFilter":
        out = HabitFilter.__new__(HabitFilter)
        out.__dict__.update(self.__dict__)
        out.w, out.f = self.w.copy(), [f.copy() for f in self.f]
        return out

    def predict(self, t: float) -> None:
        d = max(0.0, t - self.now)
        self.now = t
        s = math.exp(-self.hub.rate * d)
        m = self.w.sum(1)                                                    # [k, a]
        fresh = np.maximum(m @ expm(self.gen * d) - m * s, 0.0)
        self.w = np.concatenate([fresh[:, None], self.w * s], axis=1)
        for i, (g, p) in enumerate(zip(self.hub.groups, self.hub.priors)):
            keep = math.exp(-g.rate * d)
            if i == self.group:
                p = self.tables[:, None]
                self.f[i] = np.concatenate([p, keep * self.f[i] + (1 - keep) * p], axis=1)
            else:
                self.f[i] = np.concatenate([p[None], keep * self.f[i] + (1 - keep) * p[None]])
        alive = self.w.sum((0, 2)) > 1e-14 * self.w.sum()
        self.w = self.w[:, alive]
        self.f = [f[:, alive] if i == self.group else f[alive] for i, f in enumerate(self.f)]

    def update(self, reported: dict[int, int], extra: Any = None) -> None:
        """Condition on one sighting's reports (``extra``: passed to ``hub.instant``)."""
        for i in range(len(self.hub.groups)):
            lik = self.hub.likelihood(i, reported)
            z = self.f[i] @ lik                                          # [(k,) j, a]
            self.f[i] = self.f[i] * lik / np.maximum(z[..., None], 1e-300)
            self.w = self.w * z
        if self.hub.instant is not None:
            self.w = self.w * self.hub.instant(extra)[None, None, :]
        total = float(self.w.sum())
        self.log_evidence += math.log(max(total, 1e-300))
        self.w = self.w / max(total, 1e-300)

    def marginals(self) -> dict[int, np.ndarray]:
        """Role id -> predictive over the role's reported values."""
        out = {}
        shared = self.w.sum(0)
        for i, (g, f) in enumerate(zip(self.hub.groups, self.f)):
            px = np.einsum("kja,kjax->x", self.w, f) if i == self.group else np.einsum("ja,jax->x", shared, f)
            for r, m in zip(g.roles, g.maps):
                true = np.bincount(m, weights=px, minlength=self.hub.noise[r].shape[0])
                out[r] = true @ self.hub.noise[r]
        return out

    def habit_posterior(self) -> np.ndarray:
        """``P(hypothesis | sightings so far)``, in the order of the hypotheses."""
        return self.w.sum((1, 2))
