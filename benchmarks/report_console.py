"""The report's section on the console page (``benchmarks/report.py`` imports this module, which
registers it): page load to a drawn object list and an ask drawn after typing, in headless Chromium,
from ``docs/results/console.json`` (``benchmarks/console.py``)."""

from __future__ import annotations

import json
from pathlib import Path

from report_common import markdown, section


def _verdict(value: float, target: float) -> str:
    return f"<= {target:.0f} ms: {'met' if value <= target else f'missed by {value - target:.0f} ms'}"


@section("console")
def console(results: Path) -> str:
    d = json.loads((results / "console.json").read_text())
    warm, asks, targets = d["warm"], d["asks"], d["targets"]
    rows = [["page load -> object list drawn, first load (object memory not yet fitted)",
             f"{d['cold']['list_drawn_ms']:.0f}", "", "", _verdict(d["cold"]["list_drawn_ms"], targets["list_drawn_ms"])],
            ["page load -> predicted places filled in, first load (fits the object memory)",
             f"{d['cold']['predicted_drawn_ms']:.0f}", "", "", ""],
            ["page load -> object list drawn", f"{warm['list_drawn_ms']['median']:.0f}",
             f"{warm['list_drawn_ms']['min']:.0f}", f"{warm['list_drawn_ms']['max']:.0f}",
             _verdict(warm["list_drawn_ms"]["median"], targets["list_drawn_ms"])],
            ["page load -> predicted places filled in", f"{warm['predicted_drawn_ms']['median']:.0f}",
             f"{warm['predicted_drawn_ms']['min']:.0f}", f"{warm['predicted_drawn_ms']['max']:.0f}", ""]]
    for kind, what in (("pairs", "role=value pairs (one target)"), ("words", "words (room x location, joint)")):
        a = asks[kind]
        rows.append([f"last key typed -> ask drawn, {what}", f"{a['median']:.0f}", f"{a['min']:.0f}",
                     f"{a['max']:.0f}", _verdict(a["median"], targets["ask_drawn_ms"])])
    m = d["machine"]
    head = (f"{d['objects']:,} objects, {d['observations']:,} time-stamped observations (the temporal household "
            f"world, seed {d['seed']}); {d['browser']}; {m['cores']}-core {m['note']}. Warm: median of "
            f"{warm['list_drawn_ms']['n']} full page loads; asks: {asks['pairs']['n']} and {asks['words']['n']} "
            f"typed queries; {d['ask_errors']} drawn as errors.\n\n")
    return head + markdown(["measure", "median ms", "min", "max", "target"], rows)
