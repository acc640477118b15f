"""The evaluation harness: the paper's tasks, metrics over seeds, results as data, JSON and tables.

Protocol (docs/evaluation.md has the full text):

- **missing-one**: every pair of every test observation hidden in turn; all values of its role are
  ranked (values of a multi-valued target role that are still known are not candidates).
- **known-k** (k = 1..K, K capped by the longest test observation): k known pairs plus one hidden
  target sampled from a test observation; a sample is kept only if its k known pairs are not a subset
  of any train or validation observation (novel relations). Seeded; a fixed number per k.
- **object-search**: every test observation with one room and one location; knowns are its other
  pairs; all (room, location) pairs are ranked, by the product of marginals p(room|k) p(loc|k) and,
  for reasoners with ``exact_joint``, also by the chain rule p(room|k) p(loc|room,k).
- **queries**: a fixed query file evaluated exactly as written.

Filtered setting: a candidate other than the true value is removed when it also answers the query in
the data (missing-one: known + candidate is an observation of train, valid or test; known-k: known +
candidate is a subset of one). Ties use the realistic rank (mean of the optimistic and pessimistic
rank, as PyKEEN). MRR and Hits@1/2/3 are micro-averages over queries; seeds give mean and sample std.

Every reasoner is run on its own: one that is not applicable to the data (``applies_to``), unknown, or
whose fit/predict raises is reported with its reason, and the others are still scored.
"""

from __future__ import annotations

import json
import math
import sys
import time
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from linkkb.ontology import (PAD, DataFormatError, Dataset, LinkKBError, QueryBatch, QueryError,
                             ReasonerError, Schema, check_disjoint, load_schema)

from linkkb.ontology.canonical import canonicalise_all, schema_for
from linkkb.ontology.jsonl import read_jsonl
from linkkb.ontology.text import table

from .base import Reasoner, applies
from .chain import chain_joint
from .metrics import (candidate_mask, contained_in_any, cooccurring_values, filtered_mask_fast, missing_one,
                      observation_matrix, realistic_rank, summarise)

TASKS = ("missing-one", "known-k", "object-search")
QUERY_TASK = "queries"
FORMAT_VERSION = 1
KS = (1, 2, 3)

PROTOCOL_TEXT = {
    "filtered": ("filtered setting: a candidate other than the true value is removed if the completed "
                 "query is an observation of train, valid or test (known-k: a subset of one)"),
    "ties": "ties: realistic rank = mean of optimistic and pessimistic rank (PyKEEN)",
    "average": "metrics: micro-average over queries; mean ± sample std over seeds",
}

DataSpec = "None | str | Path | Sequence[str | Path] | Dataset"


# ==== results as data ================================================================================

@dataclass
class TaskScore:
    """One reasoner, one seed, one task."""

    task: str
    test_seconds: float
    overall: dict[str, float] = field(default_factory=dict)                 # mrr, hits@1..3, n
    per_role: dict[str, dict[str, float]] = field(default_factory=dict)     # role -> metrics
    per_k: dict[int, dict[str, float]] = field(default_factory=dict)        # known-k: k -> metrics
    search: dict[str, dict[str, float]] = field(default_factory=dict)       # object-search: mode -> metrics
    queries: dict[str, list] = field(default_factory=dict)                  # columns, one entry per query


@dataclass
class SeedRun:
    """One reasoner trained with one seed, scored on every requested task."""

    seed: int
    train_seconds: float
    tasks: dict[str, TaskScore] = field(default_factory=dict)
    attention: dict[str, Any] | None = None       # {"target_roles", "known_roles", "matrix"} (LINK-AE)


@dataclass
class ReasonerResult:
    """A reasoner over all seeds; ``status`` is ok, not applicable, unavailable or failed."""

    name: str
    status: str = "ok"
    error: str | None = None
    failed_seed: int | None = None
    exact_joint: bool = False
    config: dict[str, Any] = field(default_factory=dict)
    runs: list[SeedRun] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok" and bool(self.runs)

    def _values(self, get: Callable[[SeedRun], float | None]) -> list[float]:
        out = []
        for r in self.runs:
            try:
                v = get(r)
            except KeyError:
                v = None
            if v is not None and not (isinstance(v, float) and math.isnan(v)):
                out.append(float(v))
        return out

    def stat(self, get: Callable[[SeedRun], float | None]) -> tuple[float, float]:
        """(mean, sample std) of a per-seed number; nan when no seed has it."""
        return mean_std(self._values(get))

    def metric(self, task: str, key: str = "mrr") -> tuple[float, float]:
        return self.stat(lambda r: r.tasks[task].overall[key])

    def role_metric(self, task: str, role: str, key: str = "mrr") -> tuple[float, float]:
        return self.stat(lambda r: r.tasks[task].per_role[role][key])

    def k_metric(self, k: int, key: str = "mrr") -> tuple[float, float]:
        return self.stat(lambda r: r.tasks["known-k"].per_k[k][key])

    def search_metric(self, mode: str, key: str) -> tuple[float, float]:
        return self.stat(lambda r: r.tasks["object-search"].search[mode][key])

    def train_seconds(self) -> tuple[float, float]:
        return self.stat(lambda r: r.train_seconds)

    def test_seconds(self, task: str) -> tuple[float, float]:
        return self.stat(lambda r: r.tasks[task].test_seconds)

    def to_json(self) -> dict:
        return {"name": self.name, "status": self.status, "error": self.error, "failed_seed": self.failed_seed,
                "exact_joint": self.exact_joint, "config": self.config,
                "runs": [{"seed": r.seed, "train_seconds": r.train_seconds, "attention": r.attention,
                          "tasks": {t: {"test_seconds": s.test_seconds, "overall": s.overall,
                                        "per_role": s.per_role, "per_k": {str(k): v for k, v in s.per_k.items()},
                                        "search": s.search, "queries": s.queries}
                                    for t, s in r.tasks.items()}}
                         for r in self.runs]}


@dataclass
class EvaluationResults:
    """Everything one ``evaluate`` call measured, with table and JSON renderings."""

    tasks: list[str]
    seeds: list[int]
    protocol: dict[str, Any]
    dataset: dict[str, Any]
    reasoners: list[ReasonerResult]
    splits: list[dict[str, Any]] = field(default_factory=list)    # per seed: sizes, query counts
    harness_seconds: float = 0.0      # wall time minus plugin loading, fit, predict and attention
    total_seconds: float = 0.0
    load_seconds: float = 0.0         # finding and importing the reasoner plugins (torch)

    @property
    def task(self) -> str:
        return self.tasks[0]

    def get(self, name: str) -> ReasonerResult:
        for r in self.reasoners:
            if r.name == name:
                return r
        raise KeyError(name)

    # ---- renderings (kept in this module so they need nothing but the results) ----------------
    def protocol_text(self) -> str:
        return protocol_text(self)

    def table(self, task: str | None = None) -> str:
        """Table 3 shape: model, MRR, H@1, H@2, H@3 (%, ± std over seeds), train s, test s."""
        return main_table(self, task or self._ranking_task())

    def per_role_table(self, task: str | None = None) -> str:
        """Table 5 shape: MRR (%) per target role and reasoner, with the ratio to bayes if it ran."""
        return per_role_table(self, task or self._ranking_task())

    def known_k_table(self) -> str:
        return known_k_table(self)

    def object_search_table(self) -> str:
        return object_search_table(self)

    def report(self) -> str:
        """The protocol and every table that fits the tasks run."""
        parts = [self.protocol_text()]
        for t in self.tasks:
            if t in ("missing-one", QUERY_TASK):
                parts += [main_table(self, t), per_role_table(self, t)]
            elif t == "known-k":
                parts += [main_table(self, t), known_k_table(self)]
            elif t == "object-search":
                parts.append(object_search_table(self))
        parts.append(problems_text(self))
        parts.append(f"time: {self.total_seconds:.2f} s total = {self.load_seconds:.2f} s loading reasoners + "
                     f"fit/predict + {self.harness_seconds:.2f} s harness (data, queries, filtering, ranking)")
        return "\n\n".join(p for p in parts if p)

    def _ranking_task(self) -> str:
        for t in self.tasks:
            if t != "object-search":
                return t
        raise ValueError("object-search has no MRR table; use object_search_table()")

    def to_json(self) -> dict:
        """The full results: protocol, data, per reasoner and seed all metrics and every query's rank."""
        return _clean({"linkkb_evaluation": FORMAT_VERSION, "tasks": self.tasks, "seeds": self.seeds,
                       "protocol": self.protocol, "dataset": self.dataset, "splits": self.splits,
                       "harness_seconds": self.harness_seconds, "total_seconds": self.total_seconds,
                       "load_seconds": self.load_seconds,
                       "reasoners": [r.to_json() for r in self.reasoners]})

    def write_json(self, path: str | Path) -> Path:
        """Write ``to_json()`` (temp file + rename, never half-written)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.to_json(), separators=(",", ":")))
        tmp.replace(path)
        return path

    def plots(self, folder: str | Path) -> list[Path]:
        """Write the PNG figures that fit the tasks run (matplotlib is imported only here)."""
        from .plots import write_plots

        return write_plots(self, folder)


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof=1; 0 for one value; nan for none)."""
    if not values:
        return float("nan"), float("nan")
    a = np.asarray(values, dtype=np.float64)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0


def _clean(x: Any) -> Any:
    """JSON-ready: numpy scalars to Python, NaN/inf to null."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


# ==== data ============================================================================================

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


Reader = Callable[[Path], list]


def _read_files(paths: Sequence[str | Path], read: Reader) -> list:
    out = []
    for p in paths:
        out.extend(read(Path(p)))
    return out


def _as_paths(spec: Any) -> list[str | Path]:
    return [spec] if isinstance(spec, (str, Path)) else list(spec)


def load_split_files(train: Any, test: Any, valid: Any = None, schema: "str | Path | Schema" = "link",
                     report: Callable[[str], None] | None = None, read: Reader = read_jsonl) -> Splits:
    """User-given splits (paths or Datasets) under one schema (``infer`` reads all files); raises
    ``DataFormatError`` naming the object id when two splits share an object. ``read`` reads one
    file into observations (JSONL here; ``linkkb.evaluate`` passes the KB's reader of every format)."""

    given = {"train": train, "valid": valid, "test": test}
    if all(isinstance(v, Dataset) or v is None for v in given.values()):
        sch = train.schema
        parts = {}
        for k, v in given.items():
            if v is not None and v.schema != sch:
                raise DataFormatError(f"the {k} split uses schema {v.schema.name!r}, not the train split's {sch.name!r}")
            parts[k] = replace(v if v is not None else train.subset([]), part=k)
    else:
        if any(isinstance(v, Dataset) for v in given.values()):
            raise DataFormatError("give the train, valid and test splits all as files or all as Datasets")
        obs = {}
        for k, v in given.items():
            rows = _read_files(_as_paths(v), read) if v is not None else []
            # an observation without an object id is its own object, named per split so ids never collide
            obs[k] = [o if o.object_id is not None else replace(o, object_id=f"{k}-row{i}") for i, o in enumerate(rows)]
        sch, _ = schema_for(schema, [o for part in obs.values() for o in part], report)  # infer over all files
        name = Path(_as_paths(train)[0]).stem
        parts = {k: Dataset.from_observations(sch, canonicalise_all(sch, v), name=name) for k, v in obs.items()}
        parts = {k: replace(v, part=k) for k, v in parts.items()}
    check_disjoint({k: v for k, v in parts.items() if len(v)})
    if not len(parts["train"]) or not len(parts["test"]):
        raise DataFormatError("the train and the test split must each hold at least one observation")
    return Splits(parts["train"], parts["valid"], parts["test"], "files")


def load_data(data: Any = None, schema: "str | Path | Schema" = "link",
              report: Callable[[str], None] | None = None, read: Reader = read_jsonl) -> Dataset:
    """The whole data set: the built-in world (None), files (paths, read with ``read``), or a Dataset."""
    if isinstance(data, Dataset):
        return data
    if data is None:
        from linkkb.ontology.world import load_observations

        return Dataset.from_observations(load_schema(schema), load_observations(), name="household")
    paths = _as_paths(data)
    observations = _read_files(paths, read)
    sch, observations = schema_for(schema, observations, report)
    return Dataset.from_observations(sch, observations, name=",".join(Path(p).stem for p in paths))


# ==== queries of one seed (shared by every reasoner) =================================================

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
    """Object search: rank every (room, location) pair for the knowns of a test observation."""

    batch: QueryBatch                 # knowns; target = room role
    room_role: int
    loc_role: int
    own: np.ndarray                   # (n,) flat index room_i * n_loc + loc_i of the observation's own pair
    acceptable: np.ndarray            # (n, n_room * n_loc) bool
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


def object_search_queries(splits: Splits, roles: tuple[str, str] = ("room", "location")) -> SearchQueries:
    """One query per test observation that has exactly one value of each search role.

    Knowns: the observation's other pairs. Own pair (Hits@K, the paper's "user's first choice"): the
    observation's (room, location). Acceptable pairs (Hits_Any@K): the (room, location) of every test
    observation of the same object with exactly the same knowns (the same object in the same state).
    """
    schema = splits.schema
    try:
        r_room, r_loc = schema.role_id(roles[0]), schema.role_id(roles[1])
    except LinkKBError as e:
        raise QueryError(f"object search needs the roles {roles[0]!r} and {roles[1]!r}: {e}") from None
    off_room, off_loc = schema.role_slice(r_room).start, schema.role_slice(r_loc).start
    n_loc = len(schema.roles[r_loc].values)
    role_of = schema.value_role
    known, own, groups, inst = [], [], [], []
    skipped = 0
    group_of: dict[tuple, int] = {}
    members: list[set[int]] = []
    for row, obj, iid in zip(splits.test.rows, splits.test.object_ids, splits.test.instance_ids):
        rooms, locs = row[role_of[row] == r_room], row[role_of[row] == r_loc]
        if len(rooms) != 1 or len(locs) != 1:
            skipped += 1
            continue
        k = row[(role_of[row] != r_room) & (role_of[row] != r_loc)]
        flat = int(rooms[0] - off_room) * n_loc + int(locs[0] - off_loc)
        key = (str(obj), tuple(k.tolist()))
        g = group_of.setdefault(key, len(members))
        if g == len(members):
            members.append(set())
        members[g].add(flat)
        known.append(k)
        own.append(flat)
        groups.append(g)
        inst.append(str(iid))
    n_pairs = len(schema.roles[r_room].values) * n_loc
    acceptable = np.zeros((len(own), n_pairs), dtype=bool)
    for i, g in enumerate(groups):
        acceptable[i, list(members[g])] = True
    batch = QueryBatch.from_lists(known, [r_room] * len(known))
    return SearchQueries(batch, r_room, r_loc, np.asarray(own, dtype=np.int64), acceptable,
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


# ==== running reasoners ===============================================================================

def predict_checked(model: Reasoner, batch: QueryBatch, batch_size: int = 8192) -> np.ndarray:
    """``model.predict`` in chunks, checked: shape (n, V) and finite, or ``ReasonerError``."""
    V = model.schema.n_values
    parts = []
    for s in range(0, len(batch), batch_size):
        p = np.asarray(model.predict(batch.slice(s, s + batch_size)))
        if p.shape != (min(batch_size, len(batch) - s), V):
            raise ReasonerError(f"predict returned shape {p.shape}, expected ({min(batch_size, len(batch) - s)}, {V})")
        if not np.isfinite(p).all():
            raise ReasonerError("predict returned NaN or infinite scores")
        parts.append(p)
    return np.concatenate(parts) if parts else np.zeros((0, V))


def score_ranking(task: str, q: RankQueries, probs: np.ndarray, schema: Schema, seconds: float) -> TaskScore:
    """Realistic ranks of the true values and their metrics: overall, per role, per k."""
    ranks = realistic_rank(probs, q.true, q.candidates)
    role = q.batch.target
    names = np.array(schema.role_names, dtype=object)
    per_role = {schema.role_names[r]: summarise(ranks[role == r]) for r in np.unique(role)}
    per_k: dict[int, dict[str, float]] = {}
    if "k" in q.extra:
        ks = np.asarray(q.extra["k"], dtype=np.int64)
        per_k = {int(k): summarise(ranks[ks == k]) for k in (q.ks or np.unique(ks).tolist())}
    columns = {"qid": q.qid.tolist(), "target_role": names[role].tolist(),
               "true_value": [schema.value_name(int(v))[1] for v in q.true],
               "n_candidates": q.candidates.sum(1).tolist(), "rank": ranks.tolist()}
    columns.update(q.extra)
    return TaskScore(task, seconds, summarise(ranks), per_role, per_k, {}, columns)


def _search_ranks(scores: np.ndarray, q: SearchQueries) -> tuple[np.ndarray, np.ndarray]:
    """Realistic rank of the own pair among all pairs, and of the best-scored acceptable pair among
    the non-acceptable ones (the position of the first acceptable answer)."""
    everything = np.ones_like(q.acceptable)
    own = realistic_rank(scores, q.own, everything)
    best = np.argmax(np.where(q.acceptable, scores, -np.inf), axis=1)
    anyr = realistic_rank(scores, best, ~q.acceptable)
    return own, anyr


def _search_metrics(own: np.ndarray, anyr: np.ndarray) -> dict[str, float]:
    out = {"mrr": float(np.mean(1.0 / own)) if len(own) else float("nan"), "n": int(len(own))}
    for k in KS:
        out[f"hits@{k}"] = float(np.mean(own <= k)) if len(own) else float("nan")
        out[f"hits_any@{k}"] = float(np.mean(anyr <= k)) if len(anyr) else float("nan")
    return out


def score_search(model: Reasoner, q: SearchQueries, batch_size: int) -> TaskScore:
    """Product of marginals for every reasoner; the chain-rule joint too when ``exact_joint``."""
    schema = model.schema
    rs, ls = schema.role_slice(q.room_role), schema.role_slice(q.loc_role)
    n, R, L = len(q), rs.stop - rs.start, ls.stop - ls.start
    t0 = time.perf_counter()
    p_room = predict_checked(model, q.batch, batch_size)[:, rs]
    p_loc = predict_checked(model, QueryBatch(q.batch.known, np.full(n, q.loc_role)), batch_size)[:, ls]
    modes = {"product": (p_room[:, :, None] * p_loc[:, None, :]).reshape(n, R * L)}
    if model.exact_joint and n:
        # p(room | k) p(loc | room, k) by the one chain-rule implementation (linkkb.reasoners.chain)
        joints = chain_joint(lambda b: predict_checked(model, b, batch_size), schema, q.batch.known_lists(),
                             [[q.room_role, q.loc_role]] * n)
        joint = np.zeros((n, R * L))
        for i, (vals, probs) in enumerate(joints):
            joint[i, (vals[:, 0] - rs.start) * L + (vals[:, 1] - ls.start)] = probs
        modes["joint"] = joint
    seconds = time.perf_counter() - t0
    search, columns = {}, {"qid": q.qid.tolist(), "instance_id": q.instance_id,
                           "n_acceptable": q.acceptable.sum(1).tolist()}
    for mode, scores in modes.items():
        own, anyr = _search_ranks(scores, q)
        search[mode] = _search_metrics(own, anyr)
        columns[f"rank_own_{mode}"] = own.tolist()
        columns[f"rank_any_{mode}"] = anyr.tolist()
    return TaskScore("object-search", seconds, {}, {}, {}, search, columns)


def attention_matrix(model: Any, q: RankQueries, schema: Schema, batch_size: int = 8192) -> dict[str, Any]:
    """Mean attention of the query position over known roles, per target role (paper Fig. 5).

    ``model.attention(batch)`` gives (n, L) weights over ``batch.known`` positions; the weights of a
    query's known positions of one role are summed, then averaged over the queries of each target role.
    """
    att = np.concatenate([np.asarray(model.attention(q.batch.slice(s, s + batch_size)), dtype=np.float64)
                          for s in range(0, len(q), batch_size)])
    known = q.batch.known
    if att.shape != known.shape:
        raise ReasonerError(f"attention returned shape {att.shape}, expected {known.shape}")
    R = schema.n_roles
    total = np.zeros((R, R))
    rows, cols = np.nonzero(known >= 0)
    np.add.at(total, (q.batch.target[rows], schema.value_role[known[rows, cols]]), att[rows, cols])
    count = np.bincount(q.batch.target, minlength=R).astype(np.float64)
    present = np.flatnonzero(count > 0)
    matrix = total[present] / count[present, None]
    return {"target_roles": [schema.role_names[r] for r in present], "known_roles": list(schema.role_names),
            "matrix": matrix.tolist()}


def _set_torch_threads(n: int) -> None:
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(int(n))


def _torch_threads() -> int | None:
    torch = sys.modules.get("torch")
    return int(torch.get_num_threads()) if torch is not None else None


def _resolve(spec: "str | type[Reasoner]") -> tuple[str, type[Reasoner] | None, str | None]:
    if isinstance(spec, type):
        if not issubclass(spec, Reasoner):
            return repr(spec), None, f"{spec!r} is not a Reasoner subclass"
        return spec.name or spec.__name__, spec, None
    from .registry import get_reasoner

    try:
        return spec, get_reasoner(spec), None
    except LinkKBError as e:
        return spec, None, str(e)


def _error_text(e: BaseException) -> str:
    where = traceback.extract_tb(e.__traceback__)
    loc = f" (at {Path(where[-1].filename).name}:{where[-1].lineno})" if where else ""
    return f"{type(e).__name__}: {e}{loc}"


def parse_seeds(text: str | int | Sequence[int]) -> list[int]:
    """``"0-4"`` -> [0..4]; ``"0,3,7-8"`` -> [0, 3, 7, 8]; ints pass through."""
    if isinstance(text, int):
        return [text]
    if not isinstance(text, str):
        return [int(s) for s in text]
    seeds: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part[1:]:
                a, b = part.split("-", 1) if not part.startswith("-") else (part, "")
                seeds.extend(range(int(a), int(b) + 1))
            elif part:
                seeds.append(int(part))
    except ValueError:
        raise DataFormatError(f"cannot read seeds {text!r}: write e.g. 0-4 or 0,2,5") from None
    if not seeds:
        raise DataFormatError(f"no seeds in {text!r}")
    return list(dict.fromkeys(seeds))


def parse_tasks(task: str | Sequence[str]) -> list[str]:
    items = [t.strip() for t in task.split(",")] if isinstance(task, str) else list(task)
    if items == ["all"]:
        items = list(TASKS)
    for t in items:
        if t not in TASKS:
            raise DataFormatError(f"unknown task {t!r}; choose from {', '.join(TASKS)} or all")
    return list(dict.fromkeys(items))


# ==== the API =========================================================================================

def evaluate(reasoners: "str | Sequence[str | type[Reasoner]]" = ("prior", "cooccur"),
             task: str | Sequence[str] = "missing-one", seeds: "str | int | Sequence[int]" = (0,),
             data: Any = None, schema: "str | Path | Schema" = "link", queries: "str | Path | None" = None,
             train: Any = None, valid: Any = None, test: Any = None,
             k_max: int = 17, samples_per_k: int = 500,
             search_roles: tuple[str, str] = ("room", "location"),
             configs: dict[str, dict[str, Any]] | None = None,
             fractions: tuple[float, float, float] = (0.7, 0.15, 0.15),
             attention: bool = False, batch_size: int = 8192, progress: bool = False,
             fit_progress: bool = False, save_queries: "str | Path | None" = None,
             threads: int | None = None, report: Callable[[str], None] | None = None,
             read: Reader = read_jsonl) -> EvaluationResults:
    """Train every reasoner on every seed and score it on the task(s); see the module docstring.

    reasoners: registered names (a list or "a,b,c") and/or ``Reasoner`` classes.
    data: None (the built-in household world), data file path(s), or a ``Dataset``; it is split by
    object with each seed. Or give ``train``/``test`` (and ``valid``) split files or Datasets: the
    split is then fixed and the seed only seeds training and sampling. ``schema``: link, a schema
    file, a Schema, or infer (over all given files). ``queries``: a query file evaluated instead of
    generated queries (task "queries"). ``configs``: reasoner name -> config overrides.
    ``attention``: also aggregate ``attention()`` of reasoners that offer it (LINK-AE, Fig. 5).
    ``save_queries``: write the generated ranking queries of each seed as query files
    (``PATH.seed<N>.<task>.jsonl``) so others can replay exactly them. ``threads``: torch intra-op
    threads for every reasoner (on a shared machine 1 can be many times faster than the default).
    """
    t_start = time.perf_counter()
    seeds = parse_seeds(seeds)
    tasks = [QUERY_TASK] if queries is not None else parse_tasks(task)
    if queries is not None and task not in ("missing-one", QUERY_TASK) and report is not None:
        report(f"a query file is given: evaluating exactly its queries (task {task!r} is not run)")
    configs = configs or {}
    fixed: Splits | None = None
    full: Dataset | None = None
    if train is not None or test is not None:
        if train is None or test is None:
            raise DataFormatError("give both a train and a test split (valid is optional)")
        if data is not None:
            raise DataFormatError("give either data (split by seed) or train/valid/test splits, not both")
        fixed = load_split_files(train, test, valid, schema, report, read)
        base = fixed.train
    else:
        full = load_data(data, schema, report, read)
        base = full
    sch = base.schema
    q_fixed = read_query_file(queries, sch) if queries is not None else None

    if isinstance(reasoners, str):
        reasoners = [r.strip() for r in reasoners.split(",") if r.strip()]
    t_load = time.perf_counter()
    resolved = [_resolve(s) for s in reasoners]      # loads the plugins (imports torch): not harness time
    load_seconds = time.perf_counter() - t_load
    if threads:
        _set_torch_threads(threads)
    names = [n for n, _, _ in resolved]
    if len(set(names)) != len(names):
        raise ReasonerError(f"a reasoner is listed twice: {names}")
    stray = sorted(set(configs) - set(names))
    if stray:
        raise ReasonerError(f"config given for {', '.join(map(repr, stray))}, which is not among the reasoners "
                            f"evaluated ({', '.join(names)})")
    results = {n: ReasonerResult(n) for n in names}
    classes: dict[str, type[Reasoner]] = {}
    data_name = base.name
    for name, cls, err in resolved:
        r = results[name]
        if cls is None:
            r.status, r.error = "unavailable", err
        else:
            r.exact_joint = bool(cls.exact_joint)
            r.config = dict(configs.get(name, {}))
            if not applies(cls, data_name):
                r.status = "not applicable"
                r.error = (f"{name} applies only to {', '.join(cls.applies_to)}; this data is "
                           f"{data_name or 'unnamed'!r}")
            else:
                classes[name] = cls
        if r.status != "ok" and report is not None:
            report(f"{name}: {r.status}: {r.error}")

    split_info: list[dict[str, Any]] = []
    fit_predict = 0.0
    from tqdm import tqdm

    bar = tqdm(total=len(seeds) * len(classes), file=sys.stderr, disable=not progress, unit="run",
               dynamic_ncols=True)
    try:
        for seed in seeds:
            if fixed is not None:
                splits = fixed
            else:
                tr, va, te = full.split(seed, fractions)            # type: ignore[union-attr]
                splits = Splits(tr, va, te, f"object-level {'/'.join(str(round(100 * f)) for f in fractions)} by seed")
            rank_q: dict[str, RankQueries] = {}
            search_q: SearchQueries | None = None
            for t in tasks:
                if t == QUERY_TASK:
                    rank_q[t] = q_fixed                                  # type: ignore[assignment]
                elif t == "missing-one":
                    rank_q[t] = missing_one_queries(splits)
                elif t == "known-k":
                    rank_q[t] = known_k_queries(splits, seed, k_max, samples_per_k)
                elif t == "object-search":
                    search_q = object_search_queries(splits, search_roles)
            if save_queries is not None:
                for t, q in rank_q.items():
                    if t != QUERY_TASK:
                        write_query_file(f"{save_queries}.seed{seed}.{t}.jsonl", q, sch)
            info: dict[str, Any] = {"seed": seed, "train": len(splits.train), "valid": len(splits.valid),
                                    "test": len(splits.test), "queries": {t: len(q) for t, q in rank_q.items()}}
            if search_q is not None:
                info["queries"]["object-search"] = len(search_q)
                info["object_search_skipped"] = search_q.skipped
            if "known-k" in rank_q:
                ks = np.asarray(rank_q["known-k"].extra["k"], dtype=np.int64)
                info["known_k_samples"] = {k: int((ks == k).sum()) for k in rank_q["known-k"].ks}
            split_info.append(info)

            for name, cls in classes.items():
                r = results[name]
                if r.status != "ok":
                    continue
                bar.set_description(f"{name} seed {seed}")
                t0 = time.perf_counter()
                try:
                    model = cls(sch, **configs.get(name, {}))
                    model.fit(splits.train, splits.valid if len(splits.valid) else None, seed=seed,
                              progress=fit_progress)
                    run = SeedRun(seed, time.perf_counter() - t0)
                    for t, q in rank_q.items():
                        t1 = time.perf_counter()
                        probs = predict_checked(model, q.batch, batch_size)
                        run.tasks[t] = score_ranking(t, q, probs, sch, time.perf_counter() - t1)
                    if search_q is not None:
                        run.tasks["object-search"] = score_search(model, search_q, batch_size)
                    fit_predict += run.train_seconds + sum(s.test_seconds for s in run.tasks.values())
                    if attention and hasattr(model, "attention"):
                        q = rank_q.get("missing-one") or rank_q.get(QUERY_TASK) or next(iter(rank_q.values()), None)
                        if q is not None and len(q):
                            t1 = time.perf_counter()
                            try:        # auxiliary: a broken attention() does not fail the reasoner
                                run.attention = attention_matrix(model, q, sch, batch_size)
                            except Exception as e:
                                run.attention = {"error": _error_text(e)}
                                if report is not None:
                                    report(f"{name}: attention() failed: {run.attention['error']}")
                            fit_predict += time.perf_counter() - t1
                    r.runs.append(run)
                except Exception as e:   # isolate: one broken reasoner must not stop the others
                    fit_predict += time.perf_counter() - t0
                    r.status, r.error, r.failed_seed = "failed", _error_text(e), seed
                    if report is not None:
                        report(f"{name} failed on seed {seed}: {r.error}")
                bar.update(1)
    finally:
        bar.close()

    total = time.perf_counter() - t_start
    protocol = {
        "tasks": tasks, "seeds": seeds,
        "split": fixed.how if fixed is not None else
        f"object-level {'/'.join(str(round(100 * f)) for f in fractions)} train/valid/test, made with each seed",
        "seed_use": "split, training and sampling" if fixed is None else "training and sampling (fixed split files)",
        "filtered": PROTOCOL_TEXT["filtered"], "ties": PROTOCOL_TEXT["ties"], "average": PROTOCOL_TEXT["average"],
        "known_k": {"k_max": k_max, "samples_per_k": samples_per_k,
                    "novelty": "known pairs not a subset of any train or valid observation"} if "known-k" in tasks else None,
        "object_search": {"roles": list(search_roles),
                          "hits": "own (room, location) of the observation within the top K",
                          "hits_any": "any acceptable pair (same object, same knowns, in test) within the top K",
                          "modes": "product = p(room|k) p(loc|k); joint = p(room|k) p(loc|room,k) (exact_joint only)"}
        if "object-search" in tasks else None,
        "queries_file": str(queries) if queries is not None else None,
        "torch_threads": _torch_threads(),
    }
    dataset = {"name": data_name, "observations": len(full) if full is not None else
               sum(len(p) for p in (fixed.train, fixed.valid, fixed.test)),               # type: ignore[union-attr]
               "objects": len(set(full.object_ids.tolist())) if full is not None else None,
               "schema": sch.name, "schema_fingerprint": sch.fingerprint,
               "roles": sch.n_roles, "values": sch.n_values, "role_names": list(sch.role_names)}
    return EvaluationResults(tasks, seeds, protocol, dataset, list(results.values()), split_info,
                             max(total - fit_predict - load_seconds, 0.0), total, load_seconds)


# ==== text tables ======================================================================================

def _pct(ms: tuple[float, float], std: bool = True) -> str:
    m, s = ms
    if math.isnan(m):
        return "-"
    return f"{100 * m:.1f} ± {100 * s:.1f}" if std else f"{100 * m:.1f}"


def _secs(ms: tuple[float, float]) -> str:
    return "-" if math.isnan(ms[0]) else (f"{ms[0]:.2f}" if ms[0] < 10 else f"{ms[0]:.0f}")


def _status_cell(r: ReasonerResult) -> str:
    return {"not applicable": "not applicable", "unavailable": "unavailable", "failed": "failed"}.get(r.status, "-")


def _table(rows, header) -> str:
    return table(rows, header)


def protocol_text(res: EvaluationResults) -> str:
    p, d = res.protocol, res.dataset
    sizes = res.splits[0] if res.splits else {}
    lines = [f"task: {', '.join(res.tasks)} on {d['name'] or 'unnamed data'} ({d['observations']} observations"
             + (f", {d['objects']} objects" if d.get("objects") else "") + f"; schema {d['schema']}, "
             f"{d['roles']} roles, {d['values']} values)",
             f"split: {p['split']}" + (f" (seed {sizes['seed']}: {sizes['train']}/{sizes['valid']}/{sizes['test']} "
                                       f"observations)" if sizes else ""),
             f"seeds: {', '.join(map(str, res.seeds))} ({p['seed_use']})",
             p["filtered"], p["ties"], p["average"]]
    if sizes.get("queries"):
        lines.append("queries per seed: " + ", ".join(f"{t} {n}" for t, n in sizes["queries"].items()))
    if p.get("known_k"):
        lines.append(f"known-k: k = 1..{p['known_k']['k_max']} (capped by arity), up to "
                     f"{p['known_k']['samples_per_k']} novel samples per k ({p['known_k']['novelty']})")
    if p.get("queries_file"):
        lines.append(f"queries: exactly those of {p['queries_file']} (candidates: target role minus filtered_out)")
    return "\n".join(lines)


def main_table(res: EvaluationResults, task: str) -> str:
    """model, MRR, H@1, H@2, H@3 (% ± std), train s, test s; status rows for the rest."""
    rows = []
    for r in res.reasoners:
        if r.ok and task in r.runs[0].tasks:
            rows.append([r.name] + [_pct(r.metric(task, k), std=len(res.seeds) > 1)
                                    for k in ("mrr", "hits@1", "hits@2", "hits@3")]
                        + [_secs(r.train_seconds()), _secs(r.test_seconds(task))])
        else:
            rows.append([r.name, _status_cell(r), "", "", "", "", ""])
    spread = f"mean ± std over {len(res.seeds)} seeds" if len(res.seeds) > 1 else "one seed"
    title = f"{task}: MRR and Hits@K (%, {spread}; filtered, realistic rank)"
    return title + "\n" + _table(rows, ["model", "MRR", "H@1", "H@2", "H@3", "train s", "test s"])


def per_role_table(res: EvaluationResults, task: str) -> str:
    """MRR (%) per target role (rows) and reasoner (columns); ratio to bayes in brackets."""
    ok = [r for r in res.reasoners if r.ok and task in r.runs[0].tasks]
    if not ok:
        return ""
    seen: dict[str, float] = {}
    for r in ok:
        for run in r.runs:
            for role, m in run.tasks[task].per_role.items():
                seen.setdefault(role, 0.0)
                seen[role] += m["n"] / (len(r.runs) * len(ok))
    order = [n for n in res.dataset.get("role_names", []) if n in seen] + \
        [n for n in seen if n not in res.dataset.get("role_names", [])]
    bayes = next((r for r in ok if r.name == "bayes"), None)
    rows = []
    for role in order:
        if role not in seen:
            continue
        row: list[object] = [role, int(round(seen[role]))]
        ref = bayes.role_metric(task, role)[0] if bayes else float("nan")
        for r in ok:
            m = r.role_metric(task, role)[0]
            cell = _pct((m, 0.0), std=False)
            if bayes is not None and r is not bayes and ref > 0 and not math.isnan(m):
                cell += f" ({m / ref:.2f})"
            row.append(cell)
        rows.append(row)
    note = " (ratio to bayes in brackets)" if bayes else ""
    return (f"{task}: MRR per target role (%, mean over seeds){note}\n"
            + _table(rows, ["role", "n"] + [r.name for r in ok]))


def known_k_table(res: EvaluationResults) -> str:
    """MRR (%) per k (columns) and reasoner (rows), with the number of samples per k."""
    ks = sorted({int(k) for s in res.splits for k in s.get("known_k_samples", {})})
    if not ks:
        return "known-k: no novel samples"
    n_row: list[object] = ["n (per seed)"] + [
        str(int(round(np.mean([s.get("known_k_samples", {}).get(k, 0) for s in res.splits])))) for k in ks]
    rows = [n_row]
    for r in res.reasoners:
        if r.ok and "known-k" in r.runs[0].tasks:
            rows.append([r.name] + [_pct(r.k_metric(k), std=False) for k in ks])
        else:
            rows.append([r.name, _status_cell(r)] + [""] * (len(ks) - 1))
    return ("known-k: MRR (%) per number of known pairs k (mean over seeds; filtered, realistic rank)\n"
            + _table(rows, ["model"] + [f"k={k}" for k in ks]))


def object_search_table(res: EvaluationResults) -> str:
    """Hits@K and Hits_Any@K (%) per reasoner and scoring mode (product, joint)."""
    rows = []
    keys = [f"hits@{k}" for k in KS] + [f"hits_any@{k}" for k in KS]
    for r in res.reasoners:
        if r.ok and "object-search" in r.runs[0].tasks:
            for mode in r.runs[0].tasks["object-search"].search:
                rows.append([r.name, mode] + [_pct(r.search_metric(mode, k), std=len(res.seeds) > 1) for k in keys]
                            + [_secs(r.train_seconds()), _secs(r.test_seconds("object-search"))])
        else:
            rows.append([r.name, _status_cell(r)] + [""] * (len(keys) + 2))
    header = ["model", "scores"] + [f"H@{k}" for k in KS] + [f"Any@{k}" for k in KS] + ["train s", "test s"]
    return ("object search: (room, location) pairs, Hits@K = own pair in top K, Hits_Any@K = any acceptable "
            "pair in top K (%)\n  product = p(room|k) p(loc|k); joint = p(room|k) p(loc|room,k) for exact-joint "
            "reasoners\n" + _table(rows, header))


def problems_text(res: EvaluationResults) -> str:
    lines = [f"  {r.name}: {r.status}" + (f" (seed {r.failed_seed})" if r.failed_seed is not None else "")
             + (f": {r.error}" if r.error else "") for r in res.reasoners if r.status != "ok"]
    return "not scored:\n" + "\n".join(lines) if lines else ""
