"""Temporal reasoners: how an object's mutable roles persist and change between sightings.

Why: "where is the mug I saw at 8 o'clock?" needs a model of change. A static reasoner answers
``P(location | class, material, ...)`` for an object seen for the first time: the long-run habit.
A sighting a minute ago says far more; one a week ago says little. A temporal reasoner learns, from
the KB's own time-stamped histories, how fast each role of each class forgets its last sighting,
and answers by mixing three distributions for a role ``r`` of an object last reported ``d_r`` seconds
ago (``d_s``: since its latest sighting of any role):

    p(v) = alpha delta_eps(v_last) + beta p_same(v) + (1 - alpha - beta) p_long(v)
    alpha = exp(-(q_c + lambda_cr) d_r)          nothing changed since the role was seen
    beta  = max(exp(-q_c d_s) - alpha, 0)        the situation is the same, the role was redrawn
    p_same = static P(v | immutable pairs, the other mutable pairs of the latest sighting)
    p_long = static P(v | immutable pairs)       the long-run distribution (any static reasoner)

Both static answers are then shrunk towards the object's own habits: with ``n(v)`` the times this
object was reported with ``v`` before, ``p <- (n(v) + kappa_r p) / (sum n + kappa_r)`` (a Dirichlet
prior with the static answer as its mean and ``kappa_r`` pseudo-counts), so an object that is always
found in one place is expected there even after a week, whatever its class usually does. With config
``habits="home"`` the answers are instead moved towards the object's posterior *home* value
(:mod:`linkkb.reasoners.temporal_habits`). Either weight is fitted per role by maximum likelihood on
a grid that includes "the static answer alone", which the fit picks on data without habits.

``delta_eps`` is the last reported value smoothed by a label-noise rate ``eps_cr``. ``q_c`` (the
rate at which the situation changes) and ``lambda_cr`` (each role's own refresh rate) are chosen
by maximum likelihood over every consecutive pair of sightings in the training histories, on a log
grid. By default one set of rates serves every class (the pooled fit); with ``min_transitions=N`` a
class with at least N transitions gets its own. On the DEV temporal worlds (household and family)
the pooled rates beat per-class rates (``N = 60``) in MRR and NLL in every time bin. It mirrors the
temporal worlds' process (:mod:`linkkb.ontology.generators.temporal`), where the situation is a
latent activity that jumps and each role group refreshes on its own clock.

A temporal reasoner never sees RDF. It gets :class:`Transitions`: encoded arrays built from
:class:`linkkb.ontology.histories.History` objects by :func:`transitions`, where the static
distributions come from any static reasoner's ``predict``. A plugin can register another
temporal reasoner through the ``linkkb_temporal_reasoners`` hook and the KB uses it by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Sequence

import numpy as np

from linkkb.ontology import ModelError, QueryBatch, Schema
from linkkb.ontology.histories import History

from . import cards, temporal_habits
from .base import Model, Reasoner
from .temporal_habits import HOME_GRID, KAPPA_GRID

RATE_GRID = np.geomspace(1.0 / (30 * 86400.0), 1.0 / 60.0, 28)      # 1 / 30 days .. 1 / minute
EPS_GRID = np.array([0.002, 0.01, 0.03, 0.06, 0.12, 0.25])
#: The pseudo-count of a role with no timed transitions to fit it on (a KB of untimed observations
#: only): the object's own reports then outweigh the static answer after about ten of them.
KAPPA_UNFITTED = 10.0
HOME_UNFITTED = 0.5            # the same for habits="home": a habit as likely as not
HABIT_MODELS = ("dirichlet", "home")
MIN_TRANSITIONS = 10 ** 9      # a class with fewer uses the pooled fit (default: always pooled; DEV)


@dataclass
class Transitions:
    """Encoded questions "what is role ``role[i]`` of this object ``gap_role[i]`` seconds after it
    was last reported as ``last[i]``" (``-1``: never reported), with the static answers ``same`` and
    ``long`` (rows over all value ids), the class value id (``-1`` unknown) and, for fitting, the
    reported answer ``target``."""

    cls: np.ndarray          # (n,) class value id or -1
    role: np.ndarray         # (n,) role id
    gap_role: np.ndarray     # (n,) seconds since the role was last reported
    gap_seen: np.ndarray     # (n,) seconds since the latest sighting
    last: np.ndarray         # (n,) value id or -1
    same: np.ndarray         # (n, V)
    long: np.ndarray         # (n, V)
    target: np.ndarray       # (n,) value id or -1
    own: np.ndarray | None = None   # (n, V) counts of the object's own earlier reports of the role

    def __len__(self) -> int:
        return len(self.role)


class TemporalReasoner(Model):
    """Base class of temporal reasoners (registered through the ``linkkb_temporal_reasoners`` hook):
    ``fit_transitions`` learns from an object's history, ``predict_transitions`` answers about it."""

    kind: ClassVar[str] = "temporal"

    def fit_transitions(self, data: Transitions) -> "TemporalReasoner":
        raise NotImplementedError

    def predict_transitions(self, data: Transitions) -> np.ndarray:
        raise NotImplementedError


class Persistence(TemporalReasoner):
    """The three-way mixture of the module docstring, with rates fitted by maximum likelihood."""

    card = cards.PERSISTENCE
    version = "0.1.0"

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """``min_transitions``: a class with fewer training transitions uses the pooled rates;
        ``habits``: how the object's own reports move the static answer (``dirichlet`` or ``home``,
        :mod:`linkkb.reasoners.temporal_habits`)."""
        return {"min_transitions": MIN_TRANSITIONS, "habits": "dirichlet"}

    def _check(self) -> None:
        if not hasattr(self, "q"):
            raise ModelError("persistence: not fitted (fit_transitions first)")

    def fit_transitions(self, data: Transitions) -> "Persistence":
        """Fit (q, lambda, eps) per class on a grid; row ``n_classes`` is the pooled fit."""
        if self.config["habits"] not in HABIT_MODELS:
            raise ModelError(f"persistence: habits must be one of {list(HABIT_MODELS)}, not {self.config['habits']!r}")
        s = self.schema
        classes = s.roles[s.role_id("class")] if "class" in s.role_names else None
        n_cls = len(classes.values) if classes else 0
        n_roles = len(s.roles)
        self.q = np.full(n_cls + 1, RATE_GRID[len(RATE_GRID) // 2])
        self.lam = np.full((n_cls + 1, n_roles), RATE_GRID[len(RATE_GRID) // 2])
        self.eps = np.full((n_cls + 1, n_roles), EPS_GRID[2])
        self.kappa = np.full(n_roles, KAPPA_GRID[-1])
        self.home = np.zeros(n_roles)
        have = data.target >= 0
        with np.errstate(over="ignore", under="ignore"):
            counts = self._fit_all(data, have, n_cls)
            self._fit_habits(data, have)
            counts = self._fit_all(data, have, n_cls)
        self.fit_info = {"transitions": int(have.sum()), "per_class": counts,
                         "pooled_q_per_hour": float(self.q[n_cls] * 3600),
                         "habits": self.config["habits"],
                         "kappa": {s.roles[r].name: float(self.kappa[r]) for r in np.unique(data.role)}}
        if self.config["habits"] == "home":
            self.fit_info["home_weight"] = {s.roles[r].name: float(self.home[r]) for r in np.unique(data.role)}
        return self

    def _fit_all(self, data: Transitions, have: np.ndarray, n_cls: int) -> dict[str, int]:
        """(q, lambda, eps) of the pooled row, then of every class with enough transitions."""
        s = self.schema
        classes = s.roles[s.role_id("class")] if n_cls else None
        data = self.habits(data)
        self._fit_rows(data, have, n_cls)
        base = s.role_slice("class").start if classes else 0
        counts = {}
        for c in range(n_cls):
            sel = have & (data.cls == base + c)
            counts[classes.values[c]] = int(sel.sum())
            if sel.sum() >= self.config["min_transitions"]:
                self._fit_rows(data, sel, c)
            else:
                self.q[c], self.lam[c], self.eps[c] = self.q[n_cls], self.lam[n_cls], self.eps[n_cls]
        return counts

    def _fit_habits(self, data: Transitions, have: np.ndarray) -> None:
        """Each role's habit weight (``kappa_r``, or ``w_r`` for ``habits="home"``): the grid value
        with the largest likelihood of the training transitions, the rates fixed."""
        home = self.config["habits"] == "home"
        grid, param = (HOME_GRID, self.home) if home else (KAPPA_GRID, self.kappa)
        idx = np.flatnonzero(have)
        sub = Transitions(*(getattr(data, f)[idx] if getattr(data, f) is not None else None
                            for f in ("cls", "role", "gap_role", "gap_seen", "last", "same", "long", "target", "own")))
        ll = []
        for value in grid:
            param[:] = value
            p = self.predict_transitions(sub)
            ll.append(np.log(np.maximum(p[np.arange(len(idx)), sub.target], 1e-300)))
        ll = np.array(ll)                                                    # [grid, n]
        param[:] = HOME_UNFITTED if home else KAPPA_UNFITTED
        for r in np.unique(sub.role):
            m = sub.role == r
            param[r] = grid[int(ll[:, m].sum(1).argmax())]

    def habits(self, data: Transitions) -> Transitions:
        """``p_same`` and ``p_long`` moved towards the object's own reports (module docstring)."""
        from dataclasses import replace

        if data.own is None:
            return data
        if self.config["habits"] == "home":
            same, long = temporal_habits.home(data.own, [data.same, data.long], self.home[data.role], data.long)
        else:
            same, long = temporal_habits.dirichlet(data.own, [data.same, data.long], self.kappa[data.role])
        return replace(data, same=same, long=long)

    def _fit_rows(self, data: Transitions, sel: np.ndarray, row: int) -> None:
        """Grid maximum likelihood of one parameter row: for each q, each role's best (lambda, eps);
        then the q with the largest total."""
        idx = np.flatnonzero(sel)
        if not len(idx):
            return
        t = data.target[idx]
        a_hit = (data.last[idx] == t).astype(np.float64)
        k = np.array([len(self.schema.roles[r].values) for r in data.role[idx]], dtype=np.float64)
        b = data.same[idx, t]
        c = data.long[idx, t]
        has_last = data.last[idx] >= 0
        q = RATE_GRID[:, None, None]
        lam = RATE_GRID[None, :, None]
        roles = np.unique(data.role[idx])
        total = np.zeros(len(RATE_GRID))
        best: dict[int, np.ndarray] = {}
        for r in roles:
            m = data.role[idx] == r
            dr, ds = data.gap_role[idx][m], data.gap_seen[idx][m]
            alpha = np.where(has_last[m], np.exp(-(q + lam) * dr), 0.0)                 # [q, l, n]
            beta = np.maximum(np.exp(-q * ds) - alpha, 0.0)
            rest = np.maximum(1.0 - alpha - beta, 0.0)
            mix = beta * b[m] + rest * c[m]                                              # [q, l, n]
            ll = np.stack([np.log(np.maximum(alpha * ((1 - e) * a_hit[m] + e / k[m]) + mix, 1e-300)).sum(-1)
                           for e in EPS_GRID], axis=-1)                                  # [q, l, e]
            flat = ll.reshape(len(RATE_GRID), -1)
            total += flat.max(1)
            best[int(r)] = flat.argmax(1)
        qi = int(total.argmax())
        self.q[row] = RATE_GRID[qi]
        for r, arg in best.items():
            li, ei = divmod(int(arg[qi]), len(EPS_GRID))
            self.lam[row, r], self.eps[row, r] = RATE_GRID[li], EPS_GRID[ei]

    def predict_transitions(self, data: Transitions) -> np.ndarray:
        """(n, V) probabilities: the mixture of the module docstring, zero outside each role."""
        self._check()
        with np.errstate(over="ignore", under="ignore"):      # exp of huge gaps: 0, never a warning
            return self._predict(data)

    def _predict(self, data: Transitions) -> np.ndarray:
        s = self.schema
        data = self.habits(data)
        row = self._rows(data.cls)
        q, lam, eps = self.q[row], self.lam[row, data.role], self.eps[row, data.role]
        has = data.last >= 0
        alpha = np.where(has, np.exp(-(q + lam) * data.gap_role), 0.0)
        beta = np.maximum(np.exp(-q * data.gap_seen) - alpha, 0.0)
        rest = np.maximum(1.0 - alpha - beta, 0.0)
        out = beta[:, None] * data.same + rest[:, None] * data.long
        mask = role_mask(s, data.role)
        k = mask.sum(1)
        out += (alpha * eps / k)[:, None] * mask
        n = np.flatnonzero(has)
        out[n, data.last[n]] += alpha[n] * (1 - eps[n])
        return out / out.sum(1, keepdims=True)

    def _rows(self, cls: np.ndarray) -> np.ndarray:
        n_cls = len(self.q) - 1
        base = self.schema.role_slice("class").start if n_cls else 0
        row = np.where(cls >= 0, cls - base, n_cls)
        return np.where((row >= 0) & (row <= n_cls), row, n_cls).astype(np.int64)

    def state(self) -> dict[str, np.ndarray]:
        self._check()
        return {"q": self.q, "lam": self.lam, "eps": self.eps, "kappa": self.kappa, "home": self.home}

    def load_state(self, tensors: dict[str, np.ndarray]) -> None:
        self.q, self.lam, self.eps, self.kappa = (np.asarray(tensors[k], dtype=np.float64)
                                                  for k in ("q", "lam", "eps", "kappa"))
        home = tensors.get("home")              # absent in a fit stored before habits="home"
        self.home = np.zeros_like(self.kappa) if home is None else np.asarray(home, dtype=np.float64)


def role_mask(schema: Schema, roles: np.ndarray) -> np.ndarray:
    """(n, V) boolean: the values of each row's role."""
    return np.asarray(schema.value_role)[None, :] == np.asarray(roles)[:, None]


# ---- building transitions from histories -----------------------------------------------------------

@dataclass
class Cursor:
    """One question about one object: its history up to (not including) time ``at``, and the role."""

    history: History
    at: float
    column: int              # tracked column of the role
    target: int = -1         # the reported value id (fitting, evaluation)


def training_cursors(histories: Sequence[History], limit: int | None = None, seed: int = 0) -> list[Cursor]:
    """Every (sighting k >= 1, reported tracked role) of every history: the questions the rates
    are fitted on (each answered from the sightings before k); a seeded sample of ``limit`` of them
    when there are more."""
    where = [(i, k, j) for i, h in enumerate(histories)
             for k, j in zip(*np.nonzero(h.values[1:] >= 0))]
    if limit is not None and len(where) > limit:
        pick = np.sort(np.random.default_rng(seed).choice(len(where), limit, replace=False))
        where = [where[i] for i in pick]
    out = []
    for i, k, j in where:
        h = histories[i]
        t = float(h.times[k + 1])
        out.append(Cursor(h.before(t), t, int(j), int(h.values[k + 1, j])))
    return out


def transitions(schema: Schema, cursors: Sequence[Cursor], static: Reasoner,
                long_cache: dict | None = None) -> Transitions:
    """Encode cursors, asking ``static`` (any static reasoner) for ``p_same`` and ``p_long`` in
    two batched predict calls (``p_long`` once per (object, role), cached in ``long_cache``)."""
    n, V = len(cursors), schema.n_values
    cls_role = schema.role_id("class") if "class" in schema.role_names else -1
    out = Transitions(np.full(n, -1, np.int64), np.zeros(n, np.int64), np.zeros(n), np.zeros(n),
                      np.full(n, -1, np.int64), np.zeros((n, V)), np.zeros((n, V)), np.full(n, -1, np.int64),
                      np.zeros((n, V)))
    same_known, long_known, long_keys, keys = [], [], {}, []
    cache = {} if long_cache is None else long_cache
    for i, cur in enumerate(cursors):
        h, j = cur.history, cur.column
        role = h.roles[j]
        fixed = list(h.evidence) if h.evidence or not h.fixed else \
            sorted({schema.value_id(r, v) for r, v in h.fixed_pairs()})
        out.role[i], out.target[i] = role, cur.target
        if cls_role >= 0:
            cl = [v for v in fixed if schema.value_role[v] == cls_role]
            out.cls[i] = cl[0] if len(cl) == 1 else -1
        last, t_last = h.last_seen(j)
        t0 = float(h.times[0]) if len(h) else cur.at
        out.last[i] = last
        np.add.at(out.own[i], h.own_reports(j), 1.0)      # untimed observations count as habits
        out.gap_role[i] = cur.at - (t_last if last >= 0 else t0) if len(h) else np.inf
        out.gap_seen[i] = cur.at - float(h.times[-1]) if len(h) else np.inf   # never seen at a time
        latest = [int(v) for c, v in enumerate(h.values[-1]) if c != j and v >= 0] if len(h) else []
        same_known.append(sorted(set(fixed) | set(latest)))
        key = (h.object_id, role, tuple(fixed))
        keys.append(key)
        if key not in cache:
            if key not in long_keys:
                long_keys[key] = len(long_known)
                long_known.append((sorted(fixed), role))
    if n:
        out.same[:] = static.predict(QueryBatch.from_lists(same_known, out.role))
    if long_known:
        probs = static.predict(QueryBatch.from_lists([k for k, _ in long_known], [r for _, r in long_known]))
        for key, row in long_keys.items():
            cache[key] = probs[row]
    for i, cur in enumerate(cursors):
        h = cur.history
        out.long[i] = cache[keys[i]]
    return out
