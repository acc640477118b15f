"""Report sections on ``auto`` and the product worlds (``benchmarks/auto_select.py``'s JSON)."""

from __future__ import annotations

import json
from pathlib import Path

from report_common import markdown, section

ROWS = ("lca", "logreg", "link-ar", "link-ae", "link-ae-paper", "blend", "auto")


def _runs(results: Path, generator: str) -> list[dict]:
    return [json.loads(f.read_text()) for f in sorted(results.glob(f"auto-{generator}-test-s*.json"))]


@section("auto-test")
def auto_test(results: Path) -> str:
    """Per world of each construction: MRR / bayes and NLL / bayes of every row, and auto's choice."""
    rows = []
    for gen in ("family", "products"):
        done = sorted(((w, run, r) for run in _runs(results, gen) for w, r in run.get("worlds", {}).items()),
                      key=lambda x: (int(x[0].split("-")[1]), x[1]["seed"]))
        for w, run, r in done:
            b = r["bayes"]
            rows.append([w, f"{run['seed']}", r["choice"]]
                        + [f"{r[n]['mrr'] / b['mrr']:.3f}" if n in r else "skipped" for n in ROWS]
                        + [f"{r[n]['nll'] / b['nll']:.2f}" if n in r else "-" for n in ("link-ar", "blend", "auto")]
                        + [f"{r['auto_s']:.0f}"])
    return markdown(["world", "seed", "auto chose"] + [f"{n} MRR/bayes" for n in ROWS]
                    + ["link-ar NLL/bayes", "blend NLL/bayes", "auto NLL/bayes", "auto train s"], rows)


@section("auto-test-medians")
def auto_test_medians(results: Path) -> str:
    """Per construction: each row's median over the TEST worlds run (``auto_select.medians``) and
    auto against the best single row, logreg and the paper recipe."""
    from auto_select import medians

    files = [str(f) for gen in ("family", "products") for f in sorted(results.glob(f"auto-{gen}-test-s*.json"))]
    rows = []
    for gen, m in medians(files).items():
        r = m["rows"]
        rows.append([gen, f"{len(m['worlds'])}", ",".join(map(str, m["seeds"]))]
                    + [f"{r[n]['mrr']:.3f}" for n in ROWS] + [f"{r['auto']['nll']:.2f}", f"{r['blend']['nll']:.2f}",
                       f"{m['auto_minus_best']:+.3f} ({m['best_single']})", f"{m['auto_minus_logreg']:+.3f}",
                       f"{-m['auto_below_logreg_worst']:+.3f}", f"{m['auto_ge_paper']} of {m['paper_worlds']}"])
    return markdown(["family", "TEST worlds", "seeds"] + [f"{n} MRR/bayes" for n in ROWS]
                    + ["auto NLL/bayes", "blend NLL/bayes", "auto - best single", "auto - logreg",
                       "auto - logreg, worst world", "auto >= paper recipe"], rows)


@section("auto-household-time")
def auto_household_time(results: Path) -> str:
    """Training seconds of link-ar and auto on the household world, one run side by side."""
    f = results / "auto-household-time.json"
    if not f.exists():
        return "(not measured)\n"
    d = json.loads(f.read_text())
    h = d["household"]
    return markdown(["link-ar train s", "auto train s", "auto / link-ar", "auto chose", "load at start"],
                    [[f"{h['link-ar']:.0f}", f"{h['auto']:.0f}", f"{h['ratio']:.2f}", h["auto_choice"],
                      f"{d['load_at_start']:.1f}"]])
