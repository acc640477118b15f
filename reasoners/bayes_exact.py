"""What the exact posteriors of generated worlds share (:mod:`linkkb.reasoners.bayes_worlds`,
:mod:`linkkb.reasoners.bayes_products`): the caller's schema mapped onto the world's by (role,
value) names, the knowns of a batch read as evidence per world role, and answering in chunks.

A schema inferred from the world's files (another value order, unseen values left out) works too:
answers are computed in the world's own value ids and returned in the caller's.
"""

from __future__ import annotations

import numpy as np

from linkkb.ontology import PAD, QueryBatch, ReasonerError, Schema

LOG_FLOOR = 1e-300
CHUNK = 512                 # queries per vectorised block


def safe_log(p: np.ndarray) -> np.ndarray:
    """log p with zeros floored at ``LOG_FLOOR`` (an impossible value stays finite)."""
    return np.log(np.maximum(p, LOG_FLOOR))


class ExactPosterior:
    """Base of a world's exact ``P(target value | knowns)`` in the ids of ``schema``; a subclass
    answers one chunk of queries in :meth:`answer_chunk`."""

    def __init__(self, world, schema: Schema, multi_roles: list[int]) -> None:
        ws = world.schema
        self.world = world
        self.schema = schema
        self.multi_roles = multi_roles
        self.offsets = np.array([ws.role_slice(i).start for i in range(ws.n_roles)])
        to_world = np.zeros(schema.n_values, dtype=np.int64)
        for gid, (role, value) in enumerate(schema.value_names):
            try:
                to_world[gid] = ws.value_id(role, value)
            except Exception:
                raise ReasonerError(f"bayes: the schema's {role}={value!r} is not in {world.name}; "
                                    f"the data is not from this world") from None
        self.to_world = to_world
        self.role_map = np.array([ws.role_id(r.name) for r in schema.roles], dtype=np.int64)

    def predict(self, batch: QueryBatch) -> np.ndarray:
        """(n, schema.n_values) unnormalised posterior mass over each query's target role."""
        out = np.zeros((len(batch), self.schema.n_values))
        for start in range(0, len(batch), CHUNK):
            out[start:start + CHUNK] = self.answer_chunk(batch.slice(start, start + CHUNK))
        return out

    def answer_chunk(self, batch: QueryBatch) -> np.ndarray:
        """(n, schema.n_values) answers of at most ``CHUNK`` queries."""
        raise NotImplementedError

    def evidence(self, batch: QueryBatch) -> tuple[np.ndarray, dict[int, np.ndarray]]:
        """Reported value index per single-valued world role (-1: not known) and a known-value mask
        per multi-valued role."""
        w = self.world
        n = len(batch)
        obs = np.full((n, len(w.roles)), -1, dtype=np.int64)
        multi = {r: np.zeros((n, w.roles[r].n_values), dtype=bool) for r in self.multi_roles}
        rows, cols = np.nonzero(batch.known != PAD)
        wid = self.to_world[batch.known[rows, cols]]
        wrole = w.schema.value_role[wid]
        widx = wid - self.offsets[wrole]
        for q, r, v in zip(rows.tolist(), wrole.tolist(), widx.tolist()):
            if r in multi:
                multi[r][q, v] = True
            else:
                obs[q, r] = v
        return obs, multi

    def write_scores(self, out: np.ndarray, q: np.ndarray, batch: QueryBatch, world_role: int,
                     scores: np.ndarray) -> None:
        """Put the scores (len(q), K in the world's value order) of queries ``q``, all asking
        ``world_role``, into ``out`` in the caller's ids."""
        sl = self.schema.role_slice(int(batch.target[q[0]]))
        ids = self.to_world[sl] - self.offsets[world_role]
        out[np.ix_(q, np.arange(sl.start, sl.stop))] = scores[:, ids]
