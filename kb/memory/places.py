"""Where a known object is, as one place: the joint over the schema's place roles (room x location).

Why: the temporal reasoner answers each role on its own, and the product of two marginals pairs
places that do not go together ("kitchen / on_dining_table") and spreads the probability of a
place over every room. A place is one thing: the finest place role (location) carries the memory,
and each coarser one (room) follows from it:

    P(room, location) = P_t(location) * P(room | location)
    P(room | location) ~ own(room, location) + N(room, location) / N(location) + 1 / n_rooms

``P_t`` is the temporal predictive of the finest place role; ``N`` counts how often the KB's
observations reported the two together (the KB's own joint distribution); ``own`` counts the
object's own such reports (its habit), so an object kept on the office shelf is found there, not in
whichever room most shelves are in. The place roles and their order (outermost first) are the
schema's declared ones (``schema.domain.place_roles``).
"""

from __future__ import annotations

from itertools import product
from typing import Any, Sequence

import numpy as np

from linkkb.ontology.histories import History

def place_roles(schema: Any) -> list[int]:
    """The place role ids, outermost first (the schema's declared ones)."""
    return [schema.role_id(n) for n in schema.domain.place_roles]


def place_counts(schema: Any, observed: Any) -> dict[tuple[int, int], np.ndarray]:
    """``{(coarser role, finer role): N}``, ``N[c, f]`` the observations that reported both values
    (local value indices), for each consecutive pair of place roles."""
    rids = place_roles(schema)
    out = {}
    value_role = np.asarray(schema.value_role)
    n = len(observed)
    row_of = np.repeat(np.arange(n), np.diff(observed.indptr))
    role_of = value_role[observed.ids] if len(observed.ids) else np.zeros(0, np.int64)
    for coarse, fine in zip(rids, rids[1:]):
        cs, fs = schema.role_slice(coarse), schema.role_slice(fine)
        c = np.full(n, -1, np.int64)
        f = np.full(n, -1, np.int64)
        c[row_of[role_of == coarse]] = observed.ids[role_of == coarse] - cs.start
        f[row_of[role_of == fine]] = observed.ids[role_of == fine] - fs.start
        both = (c >= 0) & (f >= 0)
        shape = (cs.stop - cs.start, fs.stop - fs.start)
        table = np.bincount(c[both] * shape[1] + f[both], minlength=shape[0] * shape[1])
        out[(coarse, fine)] = table.reshape(shape).astype(np.float64)
    return out


def own_counts(schema: Any, h: History, coarse: int, fine: int) -> np.ndarray:
    """The object's own co-reports of the two place roles (timed and untimed observations)."""
    cs, fs = schema.role_slice(coarse), schema.role_slice(fine)
    table = np.zeros((cs.stop - cs.start, fs.stop - fs.start))
    if coarse not in h.roles or fine not in h.roles:
        return table
    rows = h.values if not h.n_untimed else np.concatenate([h.values, h.untimed])   # type: ignore[list-item]
    c, f = rows[:, h.roles.index(coarse)], rows[:, h.roles.index(fine)]
    both = (c >= 0) & (f >= 0)
    np.add.at(table, (c[both] - cs.start, f[both] - fs.start), 1.0)
    return table


def conditional(schema: Any, h: History | None, coarse: int, fine: int,
                counts: dict[tuple[int, int], np.ndarray]) -> np.ndarray:
    """``P(coarse | fine)`` as a (n_coarse, n_fine) table whose columns sum to one (module docstring)."""
    n = counts[(coarse, fine)]
    prior = n / np.maximum(n.sum(0, keepdims=True), 1.0) + 1.0 / n.shape[0]
    table = prior + (own_counts(schema, h, coarse, fine) if h is not None else 0.0)
    return table / table.sum(0, keepdims=True)


def joint_place(schema: Any, h: History | None, tables: dict[int, np.ndarray],
                counts: dict[tuple[int, int], np.ndarray]) -> tuple[list[int], np.ndarray]:
    """(the place roles, the joint over them as an array with one axis per role, outermost first)
    from the temporal predictive of the finest one (``tables[role]``, local values)."""
    rids = [r for r in place_roles(schema) if r in tables]
    joint = np.asarray(tables[rids[-1]], dtype=np.float64)
    for k in range(len(rids) - 2, -1, -1):                    # each coarser role given the next finer one
        cond = conditional(schema, h, rids[k], rids[k + 1], counts)           # [c, f]
        joint = cond.reshape(cond.shape + (1,) * (joint.ndim - 1)) * joint[None]
    return rids, joint / joint.sum()


def joint_of(schema: Any, rids: Sequence[int], tables: Sequence[np.ndarray], h: History,
             counts: dict[tuple[int, int], np.ndarray]) -> tuple[list[tuple[str, ...]], np.ndarray]:
    """(value tuples, probabilities) over several roles of one object: the place roles among them as
    one joint place (when two or more are asked), the product with the other roles."""
    places = [r for r in place_roles(schema) if r in rids]
    given = dict(zip(rids, tables))
    axes: list[tuple[list[int], np.ndarray]] = []
    if len(places) >= 2:
        roles, joint = joint_place(schema, h, {r: given[r] for r in places}, counts)
        axes.append((roles, joint))
    for r in rids:
        if not any(r in a for a, _ in axes):
            axes.append(([r], np.asarray(given[r], dtype=np.float64)))
    order = [r for a, _ in axes for r in a]
    full = axes[0][1]
    for _, arr in axes[1:]:
        full = np.multiply.outer(full, arr)
    full = np.transpose(full, [order.index(r) for r in rids])
    names = [schema.roles[r].values for r in rids]
    values = [tuple(names[i][j] for i, j in enumerate(idx)) for idx in product(*(range(len(n)) for n in names))]
    return values, full.ravel()


def best_place(schema: Any, h: History, tables: dict[int, np.ndarray],
               counts: dict[tuple[int, int], np.ndarray]) -> tuple[dict[str, str], float]:
    """The most probable joint place of one object ({role: value}) and its probability."""
    rids, joint = joint_place(schema, h, tables, counts)
    idx = np.unravel_index(int(np.argmax(joint)), joint.shape)
    return ({schema.roles[r].name: schema.roles[r].values[int(i)] for r, i in zip(rids, idx)},
            float(joint[idx]))
