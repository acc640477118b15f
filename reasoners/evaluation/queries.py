"""The data of one seed and the queries every reasoner of that seed answers.

- ``Splits``: train / valid / test ``Dataset`` objects of one seed (``make_splits`` checks given ones);
- ``missing_one_queries``, ``known_k_queries``, ``object_search_queries``: the paper's tasks, filtered;
- ``read_query_file`` / ``write_query_file``: fixed queries in the query-file format.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from linkkb.ontology import PAD, DataFormatError, Dataset, LinkKBError, QueryBatch, QueryError, Schema, check_disjoint

from ..metrics import (candidate_mask, contained_in_any, cooccurring_values, filtered_mask_fast, missing_one,
                       observation_matrix)


@dataclass
class Splits:
    """The data of one seed: train / valid / test under one schema."""

    train: Dataset
    valid: Dataset
    test: Dataset
    how: str                          # "object-level 70/15/15 by seed" or "files"

    @property
    def schema(self) -> Schema:
        return self.train.schema


def make_splits(train: Dataset, test: Dataset, valid: Dataset | None = None, how: str = "files") -> Splits:
    """Given splits as one ``Splits``: one schema, no object in two splits (the error names it),
    train and test not empty; a missing valid split is empty."""
    sch = train.schema
    parts = {}
    for k, v in {"train": train, "valid": valid, "test": test}.items():
        if v is not None and not isinstance(v, Dataset):
            raise DataFormatError(f"the {k} split must be a Dataset here (read files with linkkb.evaluate), "
                                  f"got {type(v).__name__}")
        if v is not None and v.schema != sch:
            raise DataFormatError(f"the {k} split uses schema {v.schema.name!r}, not the train split's {sch.name!r}")
        parts[k] = replace(v if v is not None else train.subset([]), part=k)
    check_disjoint({k: v for k, v in parts.items() if len(v)})
    if not len(parts["train"]) or not len(parts["test"]):
        raise DataFormatError("the train and the test split must each hold at least one observation")
    return Splits(parts["train"], parts["valid"], parts["test"], how)


@dataclass
class RankQueries:
    """Ranking queries: the true value of each is ranked among its (filtered) candidates."""

    batch: QueryBatch
    true: np.ndarray                  # (n,) value ids
    candidates: np.ndarray            # (n, V) bool
    qid: np.ndarray                   # (n,) int
    extra: dict[str, list] = field(default_factory=dict)   # per-query columns for the JSON (k, instance_id)
    ks: list[int] = field(default_factory=list)             # known-k: every k asked (some may have no sample)

    def __len__(self) -> int:
        return len(self.true)


@dataclass
class SearchQueries:
    """Object search: rank every pair of the two search roles' values (a household's (room,
    location)) for the knowns of a test observation; "outer" is the first role, "inner" the second."""

    batch: QueryBatch                 # knowns; target = the outer role
    outer_role: int
    inner_role: int
    own: np.ndarray                   # (n,) flat index outer_i * n_inner + inner_i of the observation's own pair
    acceptable: np.ndarray            # (n, n_outer * n_inner) bool
    qid: np.ndarray
    instance_id: list[str]
    skipped: int = 0

    def __len__(self) -> int:
        return len(self.own)


def missing_one_queries(splits: Splits) -> RankQueries:
    """Every pair of every test observation hidden in turn, filtered against train, valid and test."""
    schema = splits.schema
    batch, true, row = missing_one(splits.test)
    cand = filtered_mask_fast(batch, true, candidate_mask(schema, batch), [splits.train, splits.valid, splits.test])
    return RankQueries(batch, true, cand, np.arange(len(true)),
                       {"instance_id": [str(x) for x in splits.test.instance_ids[row]]})


def known_k_queries(splits: Splits, seed: int, k_max: int = 17, samples: int = 500,
                    max_tries: int = 20) -> RankQueries:
    """``samples`` novel queries per k = 1..K (K = min(k_max, longest test observation - 1)).

    A draw picks a test observation uniformly, then k known pairs and one target uniformly among its
    pairs. It is kept when its knowns are not a subset of any train or validation observation and it
    is not a repeat (same knowns and target value); at most ``max_tries * samples`` draws per k, so a
    k with few novel relations (k = 1 rarely has any) gets fewer samples, reported as n.
    """
    schema = splits.schema
    rows = splits.test.rows
    lens = np.array([len(r) for r in rows])
    if not len(rows):
        return RankQueries(QueryBatch.from_lists([], []), np.zeros(0, np.int64), np.zeros((0, schema.n_values), bool),
                           np.zeros(0, np.int64), {"k": []})
    K = int(min(k_max, lens.max() - 1))
    padded = np.full((len(rows), lens.max()), PAD, dtype=np.int64)
    for i, r in enumerate(rows):
        padded[i, :len(r)] = r
    seen_before = observation_matrix([splits.train, splits.valid], schema.n_values)
    known_all: list[np.ndarray] = []
    true_all, k_all, inst_all = [], [], []
    for k in range(1, K + 1):
        rng = np.random.default_rng([seed, k])
        eligible = np.flatnonzero(lens >= k + 1)
        kept: dict[tuple, int] = {}             # (known..., target) -> test row it came from
        rejected: set[tuple] = set()
        tries, rate = 0, 0.5                   # rate: share of draws kept so far (sizes the next batch)
        while len(kept) < samples and tries < max_tries * samples and len(eligible):
            m = int(min(max(1.2 * (samples - len(kept)) / max(rate, 0.02), 64), max_tries * samples - tries))
            tries += m
            before = len(kept)
            pick = eligible[rng.integers(0, len(eligible), m)]
            keys = rng.random((m, padded.shape[1]))
            keys[padded[pick] == PAD] = np.inf                       # never pick a padding slot
            chosen = np.take_along_axis(padded[pick], np.argsort(keys, axis=1)[:, :k + 1], axis=1)
            draws = np.concatenate([np.sort(chosen[:, :k], axis=1), chosen[:, k:]], axis=1)
            fresh = [j for j, d in enumerate(map(tuple, draws.tolist())) if d not in kept and d not in rejected]
            if not fresh:
                rate = 0.0
                continue
            uniq, first = np.unique(draws[fresh], axis=0, return_index=True)
            first = np.asarray(fresh)[first]
            order = np.argsort(first)                                # keep the draw order (seeded)
            uniq, first = uniq[order], first[order]
            novel = ~contained_in_any(QueryBatch(uniq[:, :k], schema.value_role[uniq[:, k]]), seen_before,
                                      schema.n_values)
            for d, j, ok in zip(map(tuple, uniq.tolist()), first, novel):
                if not ok:
                    rejected.add(d)
                elif len(kept) < samples:
                    kept[d] = int(pick[j])
            rate = (len(kept) - before) / m
        for d, p in kept.items():
            known_all.append(np.asarray(d[:k], dtype=np.int64))
            true_all.append(d[k])
            k_all.append(k)
            inst_all.append(str(splits.test.instance_ids[p]))
    true = np.asarray(true_all, dtype=np.int64)
    batch = QueryBatch.from_lists(known_all, schema.value_role[true] if len(true) else [])
    cooc = cooccurring_values(batch, [splits.train, splits.valid, splits.test], schema.n_values)
    cooc[np.arange(len(true)), true] = False
    cand = candidate_mask(schema, batch) & ~cooc
    return RankQueries(batch, true, cand, np.arange(len(true)), {"k": k_all, "instance_id": inst_all},
                       list(range(1, K + 1)))


def search_pair(schema: Schema, roles: "Sequence[str] | None" = None) -> tuple[str, str]:
    """The two roles whose value pairs object search ranks: ``roles``, or the schema's declared
    search targets (``domain.search_targets``; a household's room and location)."""
    pair = tuple(schema.domain.search_targets if roles is None else roles)
    if len(pair) != 2:
        raise QueryError(f"object search ranks value pairs of two roles; schema {schema.name!r} "
                         f"{'declares' if roles is None else 'was given'} {len(pair)} "
                         f"({', '.join(pair) or 'none'}): give two, e.g. --search-roles A,B")
    return pair[0], pair[1]


def object_search_queries(splits: Splits, roles: "Sequence[str] | None" = None) -> SearchQueries:
    """One query per test observation that has exactly one value of each search role (``roles``;
    None: the schema's two search targets, e.g. room and location).

    Knowns: the observation's other pairs. Own pair (Hits@K, the paper's "user's first choice"): the
    observation's pair of search-role values. Acceptable pairs (Hits_Any@K): the pairs of every test
    observation of the same object with exactly the same knowns (the same object in the same state).
    """
    schema = splits.schema
    roles = search_pair(schema, roles)
    try:
        r_outer, r_inner = schema.role_id(roles[0]), schema.role_id(roles[1])
    except LinkKBError as e:
        raise QueryError(f"object search needs the roles {roles[0]!r} and {roles[1]!r}: {e}") from None
    off_outer, off_inner = schema.role_slice(r_outer).start, schema.role_slice(r_inner).start
    n_inner = len(schema.roles[r_inner].values)
    role_of = schema.value_role
    known, own, groups, inst = [], [], [], []
    skipped = 0
    group_of: dict[tuple, int] = {}
    members: list[set[int]] = []
    for row, obj, iid in zip(splits.test.rows, splits.test.object_ids, splits.test.instance_ids):
        outers, inners = row[role_of[row] == r_outer], row[role_of[row] == r_inner]
        if len(outers) != 1 or len(inners) != 1:
            skipped += 1
            continue
        k = row[(role_of[row] != r_outer) & (role_of[row] != r_inner)]
        flat = int(outers[0] - off_outer) * n_inner + int(inners[0] - off_inner)
        key = (str(obj), tuple(k.tolist()))
        g = group_of.setdefault(key, len(members))
        if g == len(members):
            members.append(set())
        members[g].add(flat)
        known.append(k)
        own.append(flat)
        groups.append(g)
        inst.append(str(iid))
    n_pairs = len(schema.roles[r_outer].values) * n_inner
    acceptable = np.zeros((len(own), n_pairs), dtype=bool)
    for i, g in enumerate(groups):
        acceptable[i, list(members[g])] = True
    batch = QueryBatch.from_lists(known, [r_outer] * len(known))
    return SearchQueries(batch, r_outer, r_inner, np.asarray(own, dtype=np.int64), acceptable,
                         np.arange(len(own)), inst, skipped)


# ---- query files -------------------------------------------------------------------------------------

QUERY_KEYS = {"qid", "known", "target_role", "true_value", "filtered_out"}


def read_query_file(path: str | Path, schema: Schema) -> RankQueries:
    """A fixed query file: one JSON object a line (see docs/evaluation.md).

    ``{"qid": 0, "known": [["class", "cup"]], "target_role": "material", "true_value": "glass",
    "filtered_out": ["plastic"]}``; qid defaults to the line number, filtered_out to []. Candidates:
    every value of the target role except filtered_out (and except known values of a multi-valued
    target). Any bad line raises with ``path:line``: ``DataFormatError`` for malformed JSON or fields,
    ``QueryError`` for names the schema does not have or a query that cannot be asked.
    """
    path = Path(path)
    if not path.exists():
        raise DataFormatError(f"no such query file: {path}")
    known, target, true, qids, filtered = [], [], [], [], []
    seen: dict[int, int] = {}
    with path.open(encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            where = f"{path}:{n}"
            try:
                d = json.loads(line)
            except json.JSONDecodeError as e:
                raise DataFormatError(f"{where}: not valid JSON: {e.msg} (column {e.colno})") from None
            if not isinstance(d, dict):
                raise DataFormatError(f"{where}: a query line must be a JSON object")
            extra = set(d) - QUERY_KEYS
            missing = {"known", "target_role", "true_value"} - set(d)
            if extra or missing:
                what = (f"missing {sorted(missing)}" if missing else "") + \
                       ("; " if extra and missing else "") + (f"unknown keys {sorted(extra)}" if extra else "")
                raise DataFormatError(f"{where}: {what} (keys: qid, known, target_role, true_value, filtered_out)")
            pairs, fo = d["known"], d.get("filtered_out", [])
            if not isinstance(pairs, list) or not all(isinstance(p, list) and len(p) == 2 for p in pairs):
                raise DataFormatError(f"{where}: 'known' must be a list of [role, value] pairs")
            if not isinstance(fo, list) or not all(isinstance(v, str) for v in fo):
                raise DataFormatError(f"{where}: 'filtered_out' must be a list of values of the target role")
            if not isinstance(d["target_role"], str) or not isinstance(d["true_value"], str):
                raise DataFormatError(f"{where}: 'target_role' and 'true_value' must be strings")
            qid = d.get("qid", n)
            if isinstance(qid, bool) or not isinstance(qid, int):
                raise DataFormatError(f"{where}: 'qid' must be an integer")
            if qid in seen:
                raise DataFormatError(f"{where}: qid {qid} was already used on line {seen[qid]}")
            seen[qid] = n
            try:
                ids = [schema.value_id(str(r), str(v)) for r, v in pairs]
                t = schema.role_id(d["target_role"])
                tv = schema.value_id(t, d["true_value"])
                fo_ids = [schema.value_id(t, v) for v in fo]
            except LinkKBError as e:
                raise QueryError(f"{where}: {e}") from None
            roles_known = schema.value_role[ids] if ids else np.zeros(0, np.int64)
            for r in set(roles_known.tolist()):
                if not schema.roles[r].multi_valued and len({i for i in ids if schema.value_role[i] == r}) > 1:
                    raise QueryError(f"{where}: role {schema.roles[r].name!r} is single-valued but is known "
                                     "with two values")
            if not schema.roles[t].multi_valued and t in roles_known:
                raise QueryError(f"{where}: target role {schema.roles[t].name!r} is also among the known pairs")
            if tv in ids:
                raise QueryError(f"{where}: the true value {d['true_value']!r} is also a known pair")
            if tv in fo_ids:
                raise QueryError(f"{where}: the true value {d['true_value']!r} is listed in filtered_out")
            known.append(sorted(set(ids)))
            target.append(t)
            true.append(tv)
            qids.append(qid)
            filtered.append(fo_ids)
    if not true:
        raise DataFormatError(f"{path}: the query file holds no queries")
    batch = QueryBatch.from_lists(known, target)
    cand = candidate_mask(schema, batch)
    for i, fo_ids in enumerate(filtered):
        cand[i, fo_ids] = False
    return RankQueries(batch, np.asarray(true, dtype=np.int64), cand, np.asarray(qids, dtype=np.int64))


def write_query_file(path: str | Path, queries: RankQueries, schema: Schema) -> Path:
    """Write ranking queries in the query-file format (filtered_out = what the filter removed), so
    exactly these queries can be replayed with ``--queries``."""
    path = Path(path)
    base = candidate_mask(schema, queries.batch)
    with path.open("w", encoding="utf-8") as f:
        for i, known in enumerate(queries.batch.known_lists()):
            removed = np.flatnonzero(base[i] & ~queries.candidates[i])
            d = {"qid": int(queries.qid[i]), "known": [list(schema.value_name(int(g))) for g in known],
                 "target_role": schema.roles[int(queries.batch.target[i])].name,
                 "true_value": schema.value_name(int(queries.true[i]))[1],
                 "filtered_out": [schema.value_name(int(g))[1] for g in removed]}
            f.write(json.dumps(d) + "\n")
    return path

