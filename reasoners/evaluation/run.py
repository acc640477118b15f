"""``evaluate``: train every reasoner on every seed, score it on the tasks, each reasoner isolated.

One seed: split (or the fixed splits), build every task's queries once, then for each reasoner
construct -> fit -> predict -> score. A reasoner that is not applicable (``applies_to``), unknown, or
raises (or breaks the ``predict`` contract) is reported with its reason; the others are scored.

Each finished run is reported (``report``: a line with its time, its MRR and what the other runs
would cost) and handed over (``on_result``: the results so far, e.g. to write them to a file). Ctrl-C
ends the evaluation with the runs that finished (``results.stopped == "interrupted"``), and with
``budget_s`` no run starts that would take it past the budget (``stopped == "budget"``).
"""

from __future__ import annotations

import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from linkkb.ontology import DataFormatError, Dataset, LinkKBError, ReasonerError, Schema, load_schema

from ..base import Reasoner, applies
from .config import EvalConfig, Report
from .protocol import PROTOCOL_TEXT, QUERY_TASK, parse_seeds, parse_tasks
from .queries import (RankQueries, SearchQueries, Splits, known_k_queries, make_splits, missing_one_queries,
                      object_search_queries, read_query_file, search_pair, write_query_file)
from .pacing import Pacing
from .results import EvaluationResults, ReasonerResult, SeedRun
from .scoring import attention_matrix, predict_checked, score_ranking, score_search



def evaluate(config: "EvalConfig | str | Sequence[str | type[Reasoner]] | None" = None, /,
             **options: Any) -> EvaluationResults:
    """Train every reasoner on every seed and score it on the task(s); see the package docstring.

    ``config``: an :class:`EvalConfig` (every option, documented there); keyword ``options`` replace
    its fields. A first argument that is not an EvalConfig names the reasoners, so
    ``evaluate(["prior", "bayes"], seeds=[0, 1])`` reads as before.
    """
    cfg = EvalConfig.make(config, options)
    t_start = time.perf_counter()
    seeds = parse_seeds(cfg.seeds)
    tasks = [QUERY_TASK] if cfg.queries is not None else parse_tasks(cfg.task)
    if cfg.queries is not None and cfg.task not in ("missing-one", QUERY_TASK) and cfg.report is not None:
        cfg.report(f"a query file is given: evaluating exactly its queries (task {cfg.task!r} is not run)")
    configs = cfg.configs or {}
    full, fixed = _data(cfg.data, cfg.schema, cfg.train, cfg.valid, cfg.test)
    base = fixed.train if fixed is not None else full
    assert base is not None
    q_fixed = read_query_file(cfg.queries, base.schema) if cfg.queries is not None else None
    if (cfg.task == "all" and cfg.search_roles is None and "object-search" in tasks
            and len(base.schema.domain.search_targets) != 2):
        tasks.remove("object-search")             # "all" means every task the schema supports
        if cfg.report is not None:
            cfg.report(f"schema {base.schema.name!r} declares no two search targets (lk:searchTargets): "
                       f"object-search is not run (give search_roles to run it)")

    t_load = time.perf_counter()
    results, classes = _reasoners(cfg.reasoners, configs, base.name, cfg.report)   # imports plugins (torch)
    load_seconds = time.perf_counter() - t_load
    if cfg.threads:
        _set_torch_threads(cfg.threads)
    search_roles = search_pair(base.schema, cfg.search_roles) if "object-search" in tasks else None
    protocol = _protocol(tasks, seeds, fixed, cfg.fractions, cfg.k_max, cfg.samples_per_k, search_roles,
                         cfg.queries)
    pacing = Pacing(len(seeds) * len(classes), cfg.budget_s)
    split_info: list[dict[str, Any]] = []
    spent = [0.0]           # seconds in the reasoners (fit, predict, attention)

    def snapshot() -> EvaluationResults:
        total = time.perf_counter() - t_start
        return EvaluationResults(tasks, seeds, protocol, _dataset_info(base, full, fixed), list(results.values()),
                                 split_info, max(total - spent[0] - load_seconds, 0.0), total, load_seconds,
                                 planned_runs=pacing.planned, finished_runs=pacing.done, stopped=pacing.stopped)

    _run_seeds(cfg, seeds, tasks, full, fixed, q_fixed, results, classes, pacing, split_info, spent, snapshot)
    return snapshot()


def _run_seeds(cfg: EvalConfig, seeds: list[int], tasks: list[str], full: Dataset | None, fixed: Splits | None,
               q_fixed: RankQueries | None, results: dict[str, ReasonerResult], classes: dict[str, type[Reasoner]],
               pacing: Pacing, split_info: list[dict[str, Any]], spent: list[float],
               snapshot: Callable[[], EvaluationResults]) -> None:
    """Every reasoner on every seed, paced (see the module docstring); fills ``split_info`` (each
    seed's splits) and ``spent`` (seconds in the reasoners)."""
    from tqdm import tqdm

    configs = cfg.configs or {}
    todo = [name for _ in seeds for name in classes]
    bar = tqdm(total=len(todo), file=sys.stderr, disable=not cfg.progress or not sys.stderr.isatty(), unit="run",
               dynamic_ncols=True)
    say = _sayer(cfg.report, bar)
    try:
        for seed in seeds:
            splits = fixed if fixed is not None else Splits(*full.split(seed, cfg.fractions),  # type: ignore[union-attr]
                                                            _split_text(cfg.fractions))
            seed_q = _seed_queries(splits, tasks, seed, q_fixed, cfg.k_max, cfg.samples_per_k, cfg.search_roles)
            if cfg.save_queries is not None:
                for t, q in seed_q.rank.items():
                    if t != QUERY_TASK:
                        write_query_file(f"{cfg.save_queries}.seed{seed}.{t}.jsonl", q, splits.schema)
            split_info.append(seed_q.info(seed, splits))
            for name, cls in classes.items():
                r = results[name]
                if r.status != "ok":            # failed on an earlier seed: its runs left the plan then
                    continue
                todo.remove(name)
                if not pacing.fits(name):
                    pacing.stopped = "budget"
                    todo.append(name)
                    break
                bar.set_description(f"{name} seed {seed}")
                seconds = _run_one(r, cls, configs.get(name, {}), splits, seed, seed_q, cfg.batch_size,
                                   cfg.fit_progress, cfg.attention, say)
                spent[0] += seconds
                pacing.finished(name, seconds)
                bar.update(1)
                todo = [n for n in todo if results[n].status == "ok"]
                say(pacing.run_line(name, seed, seconds, _mrr(r, seed), todo))
                if cfg.on_run is not None:
                    cfg.on_run(name, seed)
                if cfg.on_result is not None:
                    cfg.on_result(snapshot())
            if pacing.stopped:
                break
    except KeyboardInterrupt:
        pacing.stopped = "interrupted"
    finally:
        bar.close()
    if pacing.stopped:
        todo = [n for n in todo if results[n].status == "ok"]
        if cfg.report is not None:
            cfg.report(pacing.stop_line(todo))


def _sayer(report: Report | None, bar: Any) -> Report:
    """Report lines that do not tear an active progress bar."""
    def say(line: str) -> None:
        if report is None:
            return
        if not bar.disable:
            bar.clear()
        report(line)
        if not bar.disable:
            bar.refresh()
    return say


def _mrr(r: ReasonerResult, seed: int) -> float | None:
    """The MRR of ``r``'s run of ``seed`` on its first ranking task (None: failed or no ranking task)."""
    run = next((x for x in r.runs if x.seed == seed), None)
    task = next((t for t in run.tasks.values() if "mrr" in t.overall), None) if run is not None else None
    return float(task.overall["mrr"]) if task is not None else None


def _dataset_info(base: Dataset, full: Dataset | None, fixed: Splits | None) -> dict[str, Any]:
    """What the results say about the data: name, size, schema."""
    sch = base.schema
    return {"name": base.name, "observations": len(full) if full is not None else
            sum(len(p) for p in (fixed.train, fixed.valid, fixed.test)),               # type: ignore[union-attr]
            "objects": len(set(full.object_ids.tolist())) if full is not None else None,
            "schema": sch.name, "schema_fingerprint": sch.fingerprint,
            "roles": sch.n_roles, "values": sch.n_values, "role_names": list(sch.role_names)}


# ---- the steps ----------------------------------------------------------------------------------------

def _data(data: Any, schema: "str | Path | Schema", train: Any, valid: Any, test: Any
          ) -> tuple[Dataset | None, Splits | None]:
    """(whole data set to split by seed, or None) and (fixed splits, or None)."""
    if train is not None or test is not None:
        if train is None or test is None:
            raise DataFormatError("give both a train and a test split (valid is optional)")
        if data is not None:
            raise DataFormatError("give either data (split by seed) or train/valid/test splits, not both")
        return None, make_splits(train, test, valid)
    if data is None:
        from linkkb.ontology.generators.household import load_observations

        return Dataset.from_observations(load_schema(schema), load_observations(), name="household"), None
    if not isinstance(data, Dataset):
        raise DataFormatError(f"data must be a Dataset here, got {type(data).__name__}; read data files with "
                              "linkkb.evaluate (the KB layer reads JSONL, LINK pickles and RDF)")
    return data, None


def _reasoners(specs: "str | Sequence[str | type[Reasoner]]", configs: dict[str, dict[str, Any]],
               data_name: str, report: Report | None) -> tuple[dict[str, ReasonerResult], dict[str, type[Reasoner]]]:
    """A result per reasoner (status set for the unavailable and not applicable) and the classes to run."""
    if isinstance(specs, str):
        specs = [r.strip() for r in specs.split(",") if r.strip()]
    resolved = [_resolve(s) for s in specs]
    names = [n for n, _, _ in resolved]
    if len(set(names)) != len(names):
        raise ReasonerError(f"a reasoner is listed twice: {names}")
    stray = sorted(set(configs) - set(names))
    if stray:
        raise ReasonerError(f"config given for {', '.join(map(repr, stray))}, which is not among the reasoners "
                            f"evaluated ({', '.join(names)})")
    results = {n: ReasonerResult(n) for n in names}
    classes: dict[str, type[Reasoner]] = {}
    for name, cls, err in resolved:
        r = results[name]
        if cls is None:
            r.status, r.error = "unavailable", err
        else:
            r.exact_joint = bool(cls.exact_joint)
            r.config = dict(configs.get(name, {}))
            if not applies(cls, data_name):
                r.status = "not applicable"
                r.error = (f"{name} applies only to {', '.join(cls.applies_to or ())}; this data is "
                           f"{data_name or 'unnamed'!r}")
            else:
                classes[name] = cls
        if r.status != "ok" and report is not None:
            report(f"{name}: {r.status}: {r.error}")
    return results, classes


@dataclass
class SeedQueries:
    """Every task's queries of one seed, shared by all reasoners."""

    rank: dict[str, RankQueries] = field(default_factory=dict)
    search: SearchQueries | None = None

    def info(self, seed: int, splits: Splits) -> dict[str, Any]:
        info: dict[str, Any] = {"seed": seed, "train": len(splits.train), "valid": len(splits.valid),
                                "test": len(splits.test), "queries": {t: len(q) for t, q in self.rank.items()}}
        if self.search is not None:
            info["queries"]["object-search"] = len(self.search)
            info["object_search_skipped"] = self.search.skipped
        if "known-k" in self.rank:
            ks = np.asarray(self.rank["known-k"].extra["k"], dtype=np.int64)
            info["known_k_samples"] = {k: int((ks == k).sum()) for k in self.rank["known-k"].ks}
        return info


def _seed_queries(splits: Splits, tasks: list[str], seed: int, q_fixed: RankQueries | None, k_max: int,
                  samples_per_k: int, search_roles: tuple[str, str] | None) -> SeedQueries:
    out = SeedQueries()
    for t in tasks:
        if t == QUERY_TASK:
            out.rank[t] = q_fixed                                            # type: ignore[assignment]
        elif t == "missing-one":
            out.rank[t] = missing_one_queries(splits)
        elif t == "known-k":
            out.rank[t] = known_k_queries(splits, seed, k_max, samples_per_k)
        elif t == "object-search":
            out.search = object_search_queries(splits, search_roles)
    return out


def _run_one(r: ReasonerResult, cls: type[Reasoner], config: dict[str, Any], splits: Splits, seed: int,
             seed_q: SeedQueries, batch_size: int, fit_progress: bool, attention: bool,
             report: Report | None) -> float:
    """Construct, fit, predict and score one reasoner on one seed; on any error mark it failed.
    Returns the seconds spent in the reasoner (fit, predict, attention)."""
    sch = splits.schema
    t0 = time.perf_counter()
    try:
        model = cls(sch, **config)
        model.fit(splits.train, splits.valid if len(splits.valid) else None, seed=seed, progress=fit_progress)
        run = SeedRun(seed, time.perf_counter() - t0)
        for t, q in seed_q.rank.items():
            t1 = time.perf_counter()
            probs = predict_checked(model, q.batch, batch_size)
            run.tasks[t] = score_ranking(t, q, probs, sch, time.perf_counter() - t1)
        if seed_q.search is not None:
            run.tasks["object-search"] = score_search(model, seed_q.search, batch_size)
        spent = run.train_seconds + sum(s.test_seconds for s in run.tasks.values())
        if attention and hasattr(model, "attention"):
            q = seed_q.rank.get("missing-one") or seed_q.rank.get(QUERY_TASK) or next(iter(seed_q.rank.values()), None)
            if q is not None and len(q):
                t1 = time.perf_counter()
                try:        # auxiliary: a broken attention() does not fail the reasoner
                    run.attention = attention_matrix(model, q, sch, batch_size)
                except Exception as e:
                    run.attention = {"error": _error_text(e)}
                    if report is not None:
                        report(f"{r.name}: attention() failed: {run.attention['error']}")
                spent += time.perf_counter() - t1
        r.runs.append(run)
        return spent
    except Exception as e:   # isolate: one broken reasoner must not stop the others
        r.status, r.error, r.failed_seed = "failed", _error_text(e), seed
        if report is not None:
            report(f"{r.name} failed on seed {seed}: {r.error}")
        return time.perf_counter() - t0


def _split_text(fractions: tuple[float, float, float]) -> str:
    return f"object-level {'/'.join(str(round(100 * f)) for f in fractions)} by seed"


def _protocol(tasks: list[str], seeds: list[int], fixed: Splits | None, fractions: tuple[float, float, float],
              k_max: int, samples_per_k: int, search_roles: tuple[str, str] | None,
              queries: Any) -> dict[str, Any]:
    a, b = search_roles or ("", "")
    return {
        "tasks": tasks, "seeds": seeds,
        "split": fixed.how if fixed is not None else
        f"object-level {'/'.join(str(round(100 * f)) for f in fractions)} train/valid/test, made with each seed",
        "seed_use": "split, training and sampling" if fixed is None else "training and sampling (fixed split files)",
        "filtered": PROTOCOL_TEXT["filtered"], "ties": PROTOCOL_TEXT["ties"], "average": PROTOCOL_TEXT["average"],
        "probabilities": PROTOCOL_TEXT["probabilities"],
        "known_k": {"k_max": k_max, "samples_per_k": samples_per_k,
                    "novelty": "known pairs not a subset of any train or valid observation"} if "known-k" in tasks else None,
        "object_search": {"roles": [a, b],
                          "hits": f"own ({a}, {b}) of the observation within the top K",
                          "hits_any": "any acceptable pair (same object, same knowns, in test) within the top K",
                          "modes": f"product = p({a}|k) p({b}|k); joint = p({a}|k) p({b}|{a},k) (exact_joint only)"}
        if "object-search" in tasks else None,
        "queries_file": str(queries) if queries is not None else None,
        "torch_threads": _torch_threads(),
    }


# ---- helpers ------------------------------------------------------------------------------------------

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
    from ..registry import get_reasoner

    try:
        return spec, get_reasoner(spec, kind="static"), None
    except LinkKBError as e:
        return spec, None, str(e)


def _error_text(e: BaseException) -> str:
    where = traceback.extract_tb(e.__traceback__)
    loc = f" (at {Path(where[-1].filename).name}:{where[-1].lineno})" if where else ""
    return f"{type(e).__name__}: {e}{loc}"
