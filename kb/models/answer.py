"""Answering queries: soft evidence of both kinds, then one or several targets by the chain rule.

A query is turned into weighted hard alternatives (value-id sets), then answered:

1. beliefs (Jeffrey) give alternatives with fixed weights q(v) (products over roles);
2. likelihoods (virtual evidence) on roles V: within each alternative, the joint
   P(V = v | alternative) comes from the reasoner by the chain rule, is multiplied by the likelihoods
   and normalised, and each v becomes an alternative of its own;
3. every alternative is answered (one batched predict for a single target, the chain rule for
   several) and the answers are summed with the alternatives' weights;
4. soft evidence on a target role itself (``ask({"class": detector_likelihood}, target="class")``:
   the class posterior given a soft class reading) is applied to the answer last: a likelihood
   multiplies it and the result is normalised (Bayes' rule), a belief replaces the target's
   marginal (Jeffrey's rule: ``P'(t, u) = q(t) P(u | t)``).

The chain rule itself is :func:`linkkb.reasoners.chain.chain_joint`, shared with the evaluation
harness. The KB calls :func:`answer_queries`; reasoners see only hard ``QueryBatch`` es.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from linkkb.ontology import Distribution, Query, QueryBatch, QueryError, Schema
from linkkb.ontology.evidence import LIKELIHOOD, SoftEvidence
from linkkb.ontology.numbers import int_arg
from linkkb.reasoners.chain import chain_joint, checked_predict


@dataclass
class Plan:
    """A query in value ids: targets, Jeffrey alternatives (weight, known ids), virtual evidence
    (role id -> likelihood over the role's value ids)."""

    targets: list[int]
    alternatives: list[tuple[float, list[int]]]
    virtual: dict[int, dict[int, float]]
    on_target: dict[int, tuple[str, dict[int, float]]] = field(default_factory=dict)


def plan_query(schema: Schema, q: Query, value_id: Callable[[str, str], int] | None = None) -> Plan:
    """Validate a query against the schema and expand its beliefs (not yet its likelihoods)."""
    vid = value_id or schema.value_id
    targets = [schema.role_id(t) for t in q.targets]
    if len(set(targets)) != len(targets):
        raise QueryError(f"a target role is listed twice in {list(q.targets)}")
    combos: list[tuple[float, list[int]]] = [(1.0, [])]
    virtual: dict[int, dict[int, float]] = {}
    soft_roles: set[int] = set()
    on_target: dict[int, tuple[str, dict[int, float]]] = {}
    for r, v in q.known:
        rid = schema.role_id(r)
        if isinstance(v, str):
            g = vid(r, v)
            combos = [(w, ids + [g]) for w, ids in combos]
            continue
        if rid in targets:              # evidence on the asked role: applied to the answer (step 4)
            if rid in on_target:
                raise QueryError(f"give one soft reading of the target role {r!r}, not several")
            on_target[rid] = (v.kind if isinstance(v, SoftEvidence) else "belief", {vid(r, x): p for x, p in v})
            continue
        soft_roles.add(rid)
        if isinstance(v, SoftEvidence) and v.kind == LIKELIHOOD:
            lik = {vid(r, x): p for x, p in v}
            old = virtual.get(rid)
            if old is not None:          # two sensors on one role: independent likelihoods multiply
                lik = {g: old[g] * p for g, p in lik.items() if g in old}
                if not any(p > 0 for p in lik.values()):
                    raise QueryError(f"the likelihoods given for {schema.roles[rid].name!r} rule out every value together")
            virtual[rid] = lik
        else:
            options = [(vid(r, x), p) for x, p in v if p > 0]
            combos = [(w * p, ids + [g]) for w, ids in combos for g, p in options]
    for t in targets:
        role = schema.roles[t]
        hard_on_t = any(schema.value_role[i] == t for i in (combos[0][1] if combos else []))
        if t in soft_roles or (not role.multi_valued and hard_on_t):
            raise QueryError(f"target role {role.name!r} is also among the known pairs; "
                             "remove it from the knowns or ask for another role")
    alternatives = [(w, sorted(set(ids))) for w, ids in combos if w > 0]
    for _, ids in alternatives:
        _check_single_valued(schema, ids)
    if not alternatives:
        raise QueryError("the query's soft evidence has no alternative with positive probability")
    return Plan(targets, alternatives, virtual, on_target)


def _check_single_valued(schema: Schema, ids: Sequence[int]) -> None:
    """A single-valued role known with two values (``class=cup class=bowl``) is a contradiction."""
    for a, b in zip(ids, ids[1:]):
        r = int(schema.value_role[a])
        if r == int(schema.value_role[b]) and not schema.roles[r].multi_valued:
            name = schema.roles[r].name
            values = [schema.value_name(i)[1] for i in ids if int(schema.value_role[i]) == r]
            raise QueryError(f"role {name!r} is single-valued but the query knows {' and '.join(map(repr, values))}; "
                             f"give one value, or soft evidence such as "
                             f"{{{name!r}: {{{values[0]!r}: 0.5, {values[1]!r}: 0.5}}}}")


def expand_virtual(predict, schema: Schema, plans: Sequence[Plan]) -> list[list[tuple[float, list[int]]]]:
    """Each plan's alternatives with its virtual evidence absorbed: weights
    ``q * L(v) P(v | alternative) / sum_v L(v) P(v | alternative)``."""
    out: list[list[tuple[float, list[int]]]] = [list(p.alternatives) for p in plans]
    todo = [(i, j) for i, p in enumerate(plans) if p.virtual for j in range(len(p.alternatives))]
    if not todo:
        return out
    roles = {i: sorted(plans[i].virtual) for i, _ in todo}
    joints = chain_joint(predict, schema, [plans[i].alternatives[j][1] for i, j in todo],
                         [roles[i] for i, _ in todo])
    for i in {i for i, _ in todo}:
        out[i] = []
    for (i, j), (vals, probs) in zip(todo, joints):
        w, ids = plans[i].alternatives[j]
        lik = np.ones(len(probs))
        for col, rid in enumerate(roles[i]):
            table = plans[i].virtual[rid]
            lik *= np.array([table.get(int(g), 0.0) for g in vals[:, col]])
        post = probs * lik
        total = post.sum()
        if total <= 0:
            names = ", ".join(schema.roles[r].name for r in roles[i])
            raise QueryError(f"the virtual evidence on {names} has zero probability given the other knowns "
                             "(the reasoner gives every value the sensor allows probability zero)")
        for row, p in zip(vals, post / total):
            if p > 0:
                out[i].append((w * float(p), sorted(set(ids) | set(row.tolist()))))
    return out


def answer_queries(model, schema: Schema, queries: Sequence[Query], top_k: int | None = None,
                   value_id: Callable[[str, str], int] | None = None,
                   plans: Sequence[Plan] | None = None) -> list[Distribution]:
    """Distributions for many queries with batched predict calls (one per chain step). Every answer
    the reasoner gives is checked against the ``predict`` contract (``ReasonerFailure`` otherwise).
    ``plans``: :func:`plan_query` of each query, where the caller made them already."""
    if top_k is not None:
        top_k = int_arg(top_k, "top_k", 1, error=QueryError)
    predict = checked_predict(model, schema)
    names = [v for _, v in schema.value_names]
    if plans is None or len(plans) != len(queries):
        plans = [plan_query(schema, q, value_id) for q in queries]
    alts = expand_virtual(predict, schema, plans)
    single_idx = [i for i, p in enumerate(plans) if len(p.targets) == 1]
    joint_idx = [i for i, p in enumerate(plans) if len(p.targets) > 1]
    single = np.zeros((len(queries), schema.n_values))
    rows = [(i, w, ids) for i in single_idx for w, ids in alts[i]]
    if rows:
        probs = predict(QueryBatch.from_lists([r[2] for r in rows], [plans[r[0]].targets[0] for r in rows]))
        for (i, w, _), row in zip(rows, probs):
            single[i] += w * row
    joint: dict[int, dict[tuple, float]] = {i: {} for i in joint_idx}
    states = [(i, w, ids) for i in joint_idx for w, ids in alts[i]]
    if states:
        results = chain_joint(predict, schema, [s[2] for s in states], [plans[s[0]].targets for s in states],
                              [s[1] for s in states])
        for (i, _, _), (vals, probs) in zip(states, results):
            acc = joint[i]
            for key, p in zip(map(tuple, vals.tolist()), probs.tolist()):
                acc[key] = acc.get(key, 0.0) + p
    out = []
    for i, plan in enumerate(plans):
        roles = [schema.roles[t].name for t in plan.targets]
        if len(plan.targets) == 1:
            sl = schema.role_slice(plan.targets[0])
            known = set(alts[i][0][1])          # hard known values of a multi-valued target
            cand = np.array([g for g in range(sl.start, sl.stop) if g not in known], dtype=np.int64)
            values: list = [names[g] for g in cand.tolist()]
            probs = single[i, cand]
        else:
            keys = list(joint[i])
            values = [tuple(names[g] for g in k) for k in keys]
            probs = np.array([joint[i][k] for k in keys], dtype=np.float64)
        if plan.on_target:
            probs = _on_target(schema, plan, values, probs, names)
        d = Distribution.from_scores(roles, values, probs, model.name)
        if top_k is not None:
            d = Distribution(d.roles, d.values[:top_k], d.probs[:top_k], d.reasoner)
        out.append(d)
    return out


def _on_target(schema: Schema, plan: Plan, values: list, probs: np.ndarray, names: list[str]) -> np.ndarray:
    """The answer with the soft evidence on its own target roles applied (module doc, step 4)."""
    probs = np.asarray(probs, dtype=np.float64)
    for col, t in enumerate(plan.targets):
        if t not in plan.on_target:
            continue
        kind, table = plan.on_target[t]
        by_name = {names[g]: p for g, p in table.items()}
        of = [v[col] if isinstance(v, tuple) else v for v in values]
        weight = np.array([by_name.get(x, 0.0) for x in of])
        if kind == LIKELIHOOD:
            probs = probs * weight
        else:                           # Jeffrey: the target's marginal becomes the belief
            marginal: dict[str, float] = {}
            for x, p in zip(of, probs):
                marginal[x] = marginal.get(x, 0.0) + float(p)
            probs = np.array([p * w / marginal[x] if marginal[x] > 0 else 0.0
                              for x, p, w in zip(of, probs, weight)])
        total = probs.sum()
        if total <= 0:
            raise QueryError(f"the soft evidence on the target {schema.roles[t].name!r} gives every value the "
                             "reasoner allows probability zero")
        probs = probs / total
    return probs


def as_query(q: "Query | Mapping | tuple") -> Query:
    """A :class:`Query`, a ``(known, target)`` tuple or ``{"known": ..., "target": ...}`` as a Query."""
    if isinstance(q, Query):
        return q
    if isinstance(q, Mapping):
        return Query.make(q.get("known", {}), q.get("target", ()))
    if isinstance(q, (tuple, list)) and len(q) == 2:
        return Query.make(*q)
    raise QueryError(f"not a query: {q!r}; give a Query, a (known, target) tuple or {{'known': ..., 'target': ...}}")
