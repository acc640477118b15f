"""Results as data: per task, seed and reasoner, with JSON (``to_json``) and text renderings.

Metrics are fractions (0..1): ``mrr``, ``hits@1..3``, ``nll`` (nats), ``ece`` and ``n``. Every query's
rank and probability of its true value are kept as columns (``TaskScore.queries``), so any summary
can be recomputed from the JSON.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from . import tables
from .protocol import QUERY_TASK

FORMAT_VERSION = 2          # 2: nll, ece and each query's p_true


@dataclass
class TaskScore:
    """One reasoner, one seed, one task."""

    task: str
    test_seconds: float
    overall: dict[str, float] = field(default_factory=dict)                 # mrr, hits@1..3, nll, ece, n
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
    planned_runs: int = 0             # reasoners x seeds that were to run
    finished_runs: int = 0
    stopped: str | None = None        # "interrupted" or "budget" when it ended before every planned run

    @property
    def task(self) -> str:
        return self.tasks[0]

    def get(self, name: str) -> ReasonerResult:
        for r in self.reasoners:
            if r.name == name:
                return r
        raise KeyError(name)

    # ---- renderings (the text tables are in tables.py) ----------------------------------------
    def protocol_text(self) -> str:
        return tables.protocol_text(self)

    def table(self, task: str | None = None) -> str:
        """Table 3 shape: model, MRR, H@1, H@2, H@3 (%, ± std over seeds), NLL, ECE, train s, test s."""
        return tables.main_table(self, task or self._ranking_task())

    def per_role_table(self, task: str | None = None) -> str:
        """Table 5 shape: MRR (%) per target role and reasoner, with the ratio to bayes if it ran."""
        return tables.per_role_table(self, task or self._ranking_task())

    def known_k_table(self) -> str:
        return tables.known_k_table(self)

    def object_search_table(self) -> str:
        return tables.object_search_table(self)

    def report(self) -> str:
        """The protocol and every table that fits the tasks run."""
        parts = [self.protocol_text()]
        for t in self.tasks:
            if t in ("missing-one", QUERY_TASK):
                parts += [tables.main_table(self, t), tables.per_role_table(self, t),
                          tables.per_role_table(self, t, "nll")]
            elif t == "known-k":
                parts += [tables.main_table(self, t), tables.known_k_table(self)]
            elif t == "object-search":
                parts.append(tables.object_search_table(self))
        parts.append(tables.problems_text(self))
        if self.stopped:
            parts.append(f"partial results: {self.finished_runs} of {self.planned_runs} runs finished "
                         f"({'interrupted' if self.stopped == 'interrupted' else 'stopped at the time budget'})")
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
                       "load_seconds": self.load_seconds, "planned_runs": self.planned_runs,
                       "finished_runs": self.finished_runs, "stopped": self.stopped,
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
        from ..plots import write_plots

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

