"""Text tables of ``EvaluationResults``: the paper's Table 3 (with NLL and ECE), Table 5, the known-k
curve and object search; ratios to ``bayes`` (the exact posterior, the ceiling / floor) where it ran."""

from __future__ import annotations

import math
from typing import Any, Protocol, Sequence

import numpy as np

from linkkb.ontology.text import table

from .protocol import KS


class ReasonerResult(Protocol):
    """What the tables read of one reasoner's results (:class:`.results.ReasonerResult`). Declared
    here, not imported: results.py renders through this module, so it cannot be imported back."""

    name: str
    status: str
    error: str | None
    failed_seed: int | None
    runs: Sequence[Any]

    @property
    def ok(self) -> bool: ...
    def metric(self, task: str, key: str = "mrr") -> tuple[float, float]: ...
    def role_metric(self, task: str, role: str, key: str = "mrr") -> tuple[float, float]: ...
    def k_metric(self, k: int, key: str = "mrr") -> tuple[float, float]: ...
    def search_metric(self, mode: str, key: str) -> tuple[float, float]: ...
    def train_seconds(self) -> tuple[float, float]: ...
    def test_seconds(self, task: str) -> tuple[float, float]: ...


class EvaluationResults(Protocol):
    """What the tables read of one evaluation (:class:`.results.EvaluationResults`)."""

    tasks: list[str]
    seeds: list[int]
    protocol: dict[str, Any]
    dataset: dict[str, Any]
    reasoners: Sequence[ReasonerResult]
    splits: list[dict[str, Any]]


def _pct(ms: tuple[float, float], std: bool = True) -> str:
    m, s = ms
    if math.isnan(m):
        return "-"
    return f"{100 * m:.1f} ± {100 * s:.1f}" if std else f"{100 * m:.1f}"


def _num(ms: tuple[float, float], std: bool = True) -> str:
    m, s = ms
    if math.isnan(m):
        return "-"
    return f"{m:.3f} ± {s:.3f}" if std else f"{m:.3f}"


def _ratio(a: float, b: float) -> str:
    return "-" if math.isnan(a) or math.isnan(b) or b <= 0 else f"{a / b:.3f}"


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
             p["filtered"], p["ties"], p["average"]] + ([p["probabilities"]] if p.get("probabilities") else [])
    if sizes.get("queries"):
        lines.append("queries per seed: " + ", ".join(f"{t} {n}" for t, n in sizes["queries"].items()))
    if p.get("known_k"):
        lines.append(f"known-k: k = 1..{p['known_k']['k_max']} (capped by arity), up to "
                     f"{p['known_k']['samples_per_k']} novel samples per k ({p['known_k']['novelty']})")
    if p.get("queries_file"):
        lines.append(f"queries: exactly those of {p['queries_file']} (candidates: target role minus filtered_out)")
    return "\n".join(lines)


def main_table(res: EvaluationResults, task: str) -> str:
    """model, MRR, H@1, H@2, H@3 (% ± std), NLL (nats), ECE (%), train s, test s, and when bayes ran
    the ratios MRR / bayes and NLL / bayes; status rows for the rest."""
    ok = [r for r in res.reasoners if r.ok and task in r.runs[0].tasks]
    bayes = next((r for r in ok if r.name == "bayes"), None)
    std = len(res.seeds) > 1
    rows = []
    for r in res.reasoners:
        if r in ok:
            row = ([r.name] + [_pct(r.metric(task, k), std=std) for k in ("mrr", "hits@1", "hits@2", "hits@3")]
                   + [_num(r.metric(task, "nll"), std=std), _pct(r.metric(task, "ece"), std=False)]
                   + [_secs(r.train_seconds()), _secs(r.test_seconds(task))])
            if bayes is not None:
                row += [_ratio(r.metric(task, "mrr")[0], bayes.metric(task, "mrr")[0]),
                        _ratio(r.metric(task, "nll")[0], bayes.metric(task, "nll")[0])]
            rows.append(row)
        else:
            rows.append([r.name, _status_cell(r)] + [""] * (8 + 2 * (bayes is not None)))
    spread = f"mean ± std over {len(res.seeds)} seeds" if std else "one seed"
    title = (f"{task}: MRR and Hits@K (%, {spread}; filtered, realistic rank), NLL (nats) and ECE (%, top-1, "
             f"10 bins) of the true value's probability")
    header = ["model", "MRR", "H@1", "H@2", "H@3", "NLL", "ECE", "train s", "test s"]
    if bayes is not None:
        header += ["MRR/bayes", "NLL/bayes"]
    return title + "\n" + _table(rows, header)


def per_role_table(res: EvaluationResults, task: str, key: str = "mrr") -> str:
    """MRR (%) per target role (rows) and reasoner (columns); ratio to bayes in brackets.
    ``key="nll"``: the same for NLL (nats)."""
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
        ref = bayes.role_metric(task, role, key)[0] if bayes else float("nan")
        for r in ok:
            m = r.role_metric(task, role, key)[0]
            cell = _pct((m, 0.0), std=False) if key != "nll" else _num((m, 0.0), std=False)
            if bayes is not None and r is not bayes and ref > 0 and not math.isnan(m):
                cell += f" ({m / ref:.2f})"
            row.append(cell)
        rows.append(row)
    note = " (ratio to bayes in brackets)" if bayes else ""
    what = "NLL per target role (nats" if key == "nll" else f"{key.upper()} per target role (%"
    return (f"{task}: {what}, mean over seeds){note}\n"
            + _table(rows, ["role", "n"] + [r.name for r in ok]))


def known_k_table(res: EvaluationResults) -> str:
    """MRR (%) per k (columns) and reasoner (rows), with the number of samples per k."""
    ks = sorted({int(k) for s in res.splits for k in s.get("known_k_samples", {})})
    if not ks:
        return "known-k: no novel samples"
    n_row: list[object] = ["n (per seed)"] + [
        str(int(round(np.mean([s.get("known_k_samples", {}).get(k, 0) for s in res.splits])))) for k in ks]
    rows = [n_row]
    nll_rows: list[list[object]] = []
    for r in res.reasoners:
        if r.ok and "known-k" in r.runs[0].tasks:
            rows.append([r.name] + [_pct(r.k_metric(k), std=False) for k in ks])
            nll_rows.append([r.name] + [_num(r.k_metric(k, "nll"), std=False) for k in ks])
        else:
            rows.append([r.name, _status_cell(r)] + [""] * (len(ks) - 1))
    return ("known-k: MRR (%) per number of known pairs k (mean over seeds; filtered, realistic rank)\n"
            + _table(rows, ["model"] + [f"k={k}" for k in ks])
            + "\n\nknown-k: NLL (nats) per k\n" + _table(nll_rows, ["model"] + [f"k={k}" for k in ks]))


def object_search_table(res: EvaluationResults) -> str:
    """Hits@K and Hits_Any@K (%) per reasoner and scoring mode (product, joint)."""
    rows = []
    keys = [f"hits@{k}" for k in KS] + [f"hits_any@{k}" for k in KS]
    for r in res.reasoners:
        if r.ok and "object-search" in r.runs[0].tasks:
            for mode in r.runs[0].tasks["object-search"].search:
                rows.append([r.name, mode] + [_pct(r.search_metric(mode, k), std=len(res.seeds) > 1) for k in keys]
                            + [_num(r.search_metric(mode, "nll"), std=False), _pct(r.search_metric(mode, "ece"), std=False)]
                            + [_secs(r.train_seconds()), _secs(r.test_seconds("object-search"))])
        else:
            rows.append([r.name, _status_cell(r)] + [""] * (len(keys) + 4))
    header = (["model", "scores"] + [f"H@{k}" for k in KS] + [f"Any@{k}" for k in KS]
              + ["NLL", "ECE", "train s", "test s"])
    a, b = (res.protocol.get("object_search") or {}).get("roles") or ("a", "b")
    return (f"object search: ({a}, {b}) pairs, Hits@K = own pair in top K, Hits_Any@K = any acceptable "
            f"pair in top K (%); NLL / ECE of the own pair's probability\n  product = p({a}|k) p({b}|k); "
            f"joint = p({a}|k) p({b}|{a},k) for exact-joint reasoners\n" + _table(rows, header))


def problems_text(res: EvaluationResults) -> str:
    lines = [f"  {r.name}: {r.status}" + (f" (seed {r.failed_seed})" if r.failed_seed is not None else "")
             + (f": {r.error}" if r.error else "") for r in res.reasoners if r.status != "ok"]
    return "not scored:\n" + "\n".join(lines) if lines else ""

