"""Encoded observations for reasoners: the ``Dataset`` and the ``QueryBatch``.

Reasoners never see names or RDF: an observation is the sorted array of its global value ids (role of
id ``v`` is ``schema.value_role[v]``), a query is known value ids plus a target role id.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from .errors import DataFormatError, QueryError
from .schema import Schema
from .types import Observation, Query

PAD = -1  # padding id in QueryBatch.known


@dataclass
class Dataset:
    """Observations encoded against a schema, with object ids for object-level splits."""

    schema: Schema
    rows: list[np.ndarray]           # one sorted unique int64 array of value ids per observation
    object_ids: np.ndarray           # str array, one per row
    instance_ids: np.ndarray         # str array, one per row
    name: str = ""                   # the data set ("household" for the built-in world)
    part: str = ""                   # "train", "valid", "test" or "" for the whole

    @classmethod
    def from_observations(cls, schema: Schema, observations: Iterable[Observation], name: str = "") -> "Dataset":
        rows, objs, insts = [], [], []
        for i, o in enumerate(observations):
            rows.append(schema.encode_pairs(o.pairs))
            objs.append(o.object_id if o.object_id is not None else f"_row{i}")
            insts.append(o.instance_id if o.instance_id is not None else str(i))
        return cls(schema, rows, np.array(objs, dtype=object), np.array(insts, dtype=object), name)

    def __len__(self) -> int:
        return len(self.rows)

    def subset(self, index: Sequence[int] | np.ndarray, part: str = "") -> "Dataset":
        index = np.asarray(index, dtype=np.int64)
        return Dataset(self.schema, [self.rows[i] for i in index], self.object_ids[index],
                       self.instance_ids[index], self.name, part or self.part)

    def split(self, seed: int = 0, fractions: tuple[float, float, float] = (0.7, 0.15, 0.15)
              ) -> tuple["Dataset", "Dataset", "Dataset"]:
        """Object-level train/valid/test split: objects are shuffled with ``seed`` and cut by
        ``fractions``; every observation goes to its object's split, so no object is in two."""
        objects = np.array(sorted(set(self.object_ids.tolist())), dtype=object)
        rng = np.random.default_rng(seed)
        objects = objects[rng.permutation(len(objects))]
        n_train = int(round(fractions[0] * len(objects)))
        n_valid = int(round(fractions[1] * len(objects)))
        parts = {o: 0 for o in objects[:n_train]}
        parts.update({o: 1 for o in objects[n_train:n_train + n_valid]})
        parts.update({o: 2 for o in objects[n_train + n_valid:]})
        which = np.array([parts[o] for o in self.object_ids])
        names = ("train", "valid", "test")
        return tuple(self.subset(np.flatnonzero(which == k), names[k]) for k in range(3))  # type: ignore

    def pair_count(self) -> int:
        return int(sum(len(r) for r in self.rows))

    def value_counts(self) -> np.ndarray:
        counts = np.zeros(self.schema.n_values, dtype=np.int64)
        for r in self.rows:
            counts[r] += 1
        return counts


def check_disjoint(splits: dict[str, Dataset]) -> None:
    """Raise if an object id appears in two splits (user-given split files)."""
    seen: dict[str, str] = {}
    for name, ds in splits.items():
        for o in set(ds.object_ids.tolist()):
            if o in seen and seen[o] != name:
                raise DataFormatError(f"object {o!r} is in both the {seen[o]} and the {name} split; "
                                      "splits must be made by object")
            seen[o] = name


@dataclass
class QueryBatch:
    """Encoded queries: ``known[i]`` holds value ids padded with ``PAD``; ``target[i]`` a role id."""

    known: np.ndarray        # (n, L) int64
    target: np.ndarray       # (n,) int64

    def __len__(self) -> int:
        return len(self.target)

    @classmethod
    def from_lists(cls, known: Sequence[Sequence[int]], target: Sequence[int]) -> "QueryBatch":
        width = max([len(k) for k in known] + [1])
        arr = np.full((len(known), width), PAD, dtype=np.int64)
        for i, k in enumerate(known):
            arr[i, :len(k)] = k
        return cls(arr, np.asarray(target, dtype=np.int64))

    def known_lists(self) -> list[np.ndarray]:
        return [row[row != PAD] for row in self.known]

    def slice(self, start: int, stop: int) -> "QueryBatch":
        return QueryBatch(self.known[start:stop], self.target[start:stop])


def encode_query(schema: Schema, known: Iterable[tuple[str, str]], target: str) -> tuple[list[int], int]:
    """Value ids of the known pairs and the role id of the target.

    A single-valued target role may not be known too. A multi-valued one may: the question is then
    "which further value does it have" (known values of the role are not candidates).
    """
    ids = sorted({schema.value_id(r, v) for r, v in known})
    t = schema.role_id(target)
    if not schema.roles[t].multi_valued and any(schema.value_role[i] == t for i in ids):
        raise QueryError(f"target role {schema.roles[t].name!r} is also among the known pairs; "
                         "remove it from the knowns or ask for another role")
    return ids, t


def encode_queries(schema: Schema, queries: Sequence[Query]) -> QueryBatch:
    """Encode hard single-target queries (soft and joint queries are expanded by the KB first)."""
    known, target = [], []
    for q in queries:
        if not q.hard:
            raise QueryError("encode_queries takes hard queries; expand soft evidence first")
        ids, t = encode_query(schema, q.known, q.target)  # type: ignore[arg-type]
        known.append(ids)
        target.append(t)
    return QueryBatch.from_lists(known, target)
