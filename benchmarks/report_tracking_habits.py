"""The report's section on object tracking with and without personal habits (``benchmarks/report.py``
imports this module, which registers it): ``benchmarks/object_tracking.py``'s TEST JSON on the
temporal worlds as drawn (no habits) and with ``--habits``, per bin of time since last seen."""

from __future__ import annotations

import json
from pathlib import Path

from report_common import markdown, section

RUNS = (("household", "household (TEST seeds)", False), ("household-habits", "household (TEST seeds)", True),
        ("family", "TEST family", False), ("family-habits", "TEST family", True))


@section("object-tracking-habits")
def object_tracking_habits(results: Path) -> str:
    rows, checks = [], []
    for tag, name, habits in RUNS:
        run = json.loads((results / f"object-tracking-{tag}-test.json").read_text())
        worst = {"ratio": 1e9, "over_baselines": True, "margin": None}
        for b in run["pooled"]:
            t, f = b["temporal"]["mrr"], b["filter"]["mrr"]
            rows.append([name, "yes" if habits else "no", b["bin"], f"{b['n']:,}", f"{t:.3f}",
                         f"{b['last-seen']['mrr']:.3f}", f"{b['habit']['mrr']:.3f}", f"{b['own']['mrr']:.3f}",
                         f"{f:.3f}", f"{t / f:.3f}"])
            if b["bin"] == "all":
                continue
            worst["ratio"] = min(worst["ratio"], t / f)
            worst["over_baselines"] &= t > b["last-seen"]["mrr"] and t > b["habit"]["mrr"]
            if b["bin"] == "> 1 d":
                worst["margin"] = t - b["habit"]["mrr"]
        checks.append(f"{name}, habits {'yes' if habits else 'no'}: lowest ratio to the filter "
                      f"{worst['ratio']:.3f}; above last-seen and class-only in every bin: "
                      f"{'yes' if worst['over_baselines'] else 'no'}; past 1 day {worst['margin']:+.3f} MRR over class-only")
    table = markdown(["worlds", "personal habits", "since last seen", "queries", "persistence MRR", "last-seen",
                      "class only", "own habits", "exact filter", "ratio to filter"], rows)
    commands = "; ".join(f"`{json.loads((results / f'object-tracking-{t}-test.json').read_text())['command']}`"
                         for t, _, _ in RUNS)
    return (table + "\n" + "\n".join(f"- {c}" for c in checks) + "\n\n'class only': the static reasoner given "
            "the object's immutable pairs; 'own habits': the object's earlier reports counted, the class answer "
            f"as one pseudo-count; MRR with realistic ranks, micro-averaged over the TEST worlds (objects split 70/30 by "
            "seed). Each run's wall time is in its `.txt` (a 2-core VM shared with other work, busy). "
            f"Commands: {commands}.\n")
