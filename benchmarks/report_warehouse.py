"""The report's section on the warehouse domain (``benchmarks/report.py`` imports this module, which
registers it): missing-one MRR / bayes and object search over (zone, slot), from
``docs/results/warehouse.json`` (``benchmarks/warehouse.py``)."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from report_common import markdown, section


def _mean_sd(values: list[float], scale: float = 100.0, digits: int = 1) -> str:
    m = statistics.mean(values) * scale
    sd = statistics.stdev(values) * scale if len(values) > 1 else 0.0
    return f"{m:.{digits}f} ± {sd:.{digits}f}"


@section("warehouse")
def warehouse(results: Path) -> str:
    data = json.loads((results / "warehouse.json").read_text())
    reasoners = {r["name"]: r for r in data["reasoners"] if r["status"] == "ok"}
    bayes = statistics.mean(run["tasks"]["missing-one"]["overall"]["mrr"] for run in reasoners["bayes"]["runs"])
    a, b = data["protocol"]["object_search"]["roles"]
    rows = []
    for name, r in reasoners.items():
        miss = [run["tasks"]["missing-one"]["overall"] for run in r["runs"]]
        search = [run["tasks"]["object-search"]["search"] for run in r["runs"]]
        best = "joint" if "joint" in search[0] else "product"
        mrr = statistics.mean(m["mrr"] for m in miss)
        rows.append([name if name != "bayes" else "bayes (ceiling)", _mean_sd([m["mrr"] for m in miss]),
                     f"{100 * statistics.mean(m['hits@1'] for m in miss):.1f}",
                     f"{statistics.mean(m['nll'] for m in miss):.3f}", f"{mrr / bayes:.3f}",
                     f"{100 * statistics.mean(s[best]['hits@1'] for s in search):.1f} ({best})",
                     f"{100 * statistics.mean(s[best]['hits_any@3'] for s in search):.1f}",
                     f"{statistics.mean(run['train_seconds'] for run in r['runs']):.1f}"])
    d = data["dataset"]
    head = (f"{d['observations']} observations of {d['objects']} objects, {d['roles']} roles, {d['values']} values; "
            f"seeds {', '.join(map(str, data['seeds']))} (mean ± std over seeds); {data['machine']['cores']}-core "
            f"{data['machine']['note']}, torch threads {data['machine']['torch_threads']}.\n\n")
    return head + markdown(["model", "missing-one MRR %", "H@1 %", "NLL", "MRR / bayes",
                            f"search ({a}, {b}) H@1 %", "Any@3 %", "train s"], rows)
