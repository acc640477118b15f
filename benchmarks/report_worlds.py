"""The report's sections on the generated worlds (``benchmarks/report.py`` imports this module, which
registers them): the TEST family table, the learning curve, the ECE and NLL floors, the paper
recipe on the TEST worlds, one seed and three."""

from __future__ import annotations

import json
import re
import statistics
from pathlib import Path

from report_common import first_table, markdown, row, section, table_starting, text_tables

WORLD_REASONERS = ["link-ar", "link-ae", "lca", "logreg", "tucker-plus", "tucker", "cooccur"]


@section("worlds-test")
def worlds_test(results: Path) -> str:
    from linkkb.reasoners.evaluation.families import fmt, median, ratio

    data = json.loads((results / "worlds-test.json").read_text())["worlds"]
    worlds = [w for w in data if w != "household"]
    hh = data.get("household", {})
    out = []
    for n in WORLD_REASONERS:
        ok = [w for w in worlds if data[w].get(n, {}).get("status") == "ok"]
        mrr = [ratio(data[w][n], data[w]["bayes"]) for w in ok]
        below = [w for w in ok if n != "logreg" and data[w][n]["mrr"] < data[w]["logreg"]["mrr"]]
        train = [data[w][n]["train_s"] for w in ok]
        out.append([n, fmt(median(mrr)), fmt(min(mrr)), fmt(median([ratio(data[w][n], data[w]["bayes"], "nll")
                                                                    for w in ok]), ".2f"),
                    fmt(100 * median([data[w][n]["ece"] for w in ok]), ".1f"),
                    f"{median(train):.0f} / {max(train):.0f}",
                    "-" if n == "logreg" else f"{len(below)} of {len(worlds)}",
                    fmt(ratio(hh[n], hh["bayes"])) if n in hh else "-"])
    bayes_ece = fmt(100 * median([data[w]["bayes"]["ece"] for w in worlds]), ".1f")
    out.append(["bayes", "1", "1", "1", bayes_ece, "0", "-", "1"])
    return markdown(["reasoner", "median MRR/bayes", "min", "median NLL/bayes", "median ECE %",
                     "median / max train s", "worlds below logreg", "household MRR/bayes"], out)


@section("worlds-curve")
def worlds_curve(results: Path) -> str:
    rows = table_starting(results / "worlds-test-curve.txt", "learning curve: missing-one MRR")
    sizes = [c for c in rows[0] if c.startswith("N=")]
    return markdown(["reasoner"] + [f"{s[2:]} training objects" for s in sizes],
                    [[r["reasoner"]] + [r[s] for s in sizes] for r in rows])


@section("ece-floor")
def ece_floor(results: Path) -> str:
    path = results / "ece-floor.txt"
    med = row(first_table(path), world="median")
    text = path.read_text()
    draws = {kind: re.search(kind + r" targets, fresh test sets: .*? is ([\d.]+)%.*?<= 3% in (\d+) of (\d+) draws",
                             text) for kind in ("all", "single-valued")}
    a, sv = draws["all"], draws["single-valued"]
    return (f"On the TEST family (`docs/results/ece-floor.txt`): {med['all split %']}% on the splits; on fresh "
            f"test sets the family median is {a.group(1)}% ({sv.group(1)}% single-valued), <= 3% in "
            f"{a.group(2)} of {a.group(3)} draws; independent queries would give {med['all independent %']}%.\n")


@section("nll-floor")
def nll_floor(results: Path) -> str:
    path = results / "nll-floor.txt"
    med = row(first_table(path), world="median")
    worlds = json.loads((results / "nll-floor.json").read_text())["worlds"]
    under = sum(w["best_on_test"]["nll"] / w["bayes"]["nll"] <= 1.15 for w in worlds)
    text = (f"On the TEST family (`docs/results/nll-floor.txt`, split seed 0): the told-everything learner's median "
            f"NLL / bayes is {med['NLL/b valid-chosen']} with its smoothing chosen on validation and "
            f"{med['NLL/b test-best']} with the best smoothing on the test queries ({under} of {len(worlds)} worlds "
            f"at or below 1.15); on the same splits link-ae is at {med['link-ae NLL/b']}, link-ar at "
            f"{med['link-ar NLL/b']} and logreg at {med['logreg NLL/b']}.")
    table = first_table(path)
    ahead = [r["world"] for r in table if r["world"] != "median" and r["link-ae NLL/b"] != "-"
             and float(r["link-ae NLL/b"]) < float(r["NLL/b test-best"])]
    text += (f" link-ae is below the learner's test-best NLL on {len(ahead)} of {len(worlds)} worlds"
             + (f" ({', '.join(ahead)})" if ahead else "") + ".\n")
    curve = [r for title, r in text_tables(path).items() if title.startswith("learning curve")]
    if curve:
        sizes = [c for c in curve[0][0] if c.startswith("N=")]
        text += "\n" + markdown(["learner (NLL / bayes)"] + [f"{s[2:]} training objects" for s in sizes],
                                [[r["learner"]] + [r[s] for s in sizes] for r in curve[0]])
    return text


@section("few-objects")
def few_objects(results: Path) -> str:
    run = json.loads((results / "few-objects-test.json").read_text())
    worlds = [w for w in run["worlds"] if w != "household" and "link-ae-paper" in run["worlds"][w]]
    names = ["link-ae-paper", "link-ae", "link-ar", "logreg"]
    rows = []
    for n in names:
        cells = []
        for w in worlds:
            m, b = run["worlds"][w].get(n, {}), run["worlds"][w]["bayes"]
            cells.append(f"{m['mrr'] / b['mrr']:.3f}" if m.get("status") == "ok" else "-")
        rows.append([f"`{n}`"] + cells)
    return markdown(["MRR / bayes"] + [w.replace("world-", "") for w in worlds], rows)


@section("few-objects-seeds")
def few_objects_seeds(results: Path) -> str:
    from linkkb.reasoners.evaluation.families import logreg_check, recipe_check

    run = json.loads((results / "few-objects-test-seeds.json").read_text())
    data, seeds = run["worlds"], run["seed"]
    worlds = [w for w in data if w != "household"]
    names = ["link-ae-paper", "link-ae", "link-ar", "logreg"]
    rows = [[f"`{n}`"] + [f"{data[w][n]['mrr'] / data[w]['bayes']['mrr']:.3f}" if n in data[w] else "-"
                          for w in worlds] for n in names]
    checks = ["median MRR / bayes over worlds: " + ", ".join(
        f"{n} {statistics.median(data[w][n]['mrr'] / data[w]['bayes']['mrr'] for w in worlds if n in data[w]):.3f}"
        for n in names)]
    checks += [line.strip() for line in recipe_check(data, names).splitlines()[1:]]
    checks += ["below logreg: " + line.strip() for line in logreg_check(data, names).splitlines()[1:]
               if not line.strip().startswith("link-ae-paper")]
    rank = {w: i + 1 for i, w in enumerate(sorted(worlds, key=lambda w: data[w]["bayes"]["nll"]))}
    short = sorted((w for w in worlds if data[w]["link-ae"]["mrr"] < data[w]["link-ae-paper"]["mrr"]), key=rank.get)
    if short:
        checks.append("the worlds where link-ae is short of the recipe, by their rank in bayes' NLL (1: the most "
                      "deterministic world): " + ", ".join(f"{w} {rank[w]} of {len(worlds)}" for w in short))
    return (f"Mean over split and training seeds {', '.join(map(str, seeds))} ({len(worlds)} worlds, "
            f"`docs/results/few-objects-test-seeds.txt`):\n\n"
            + markdown(["MRR / bayes"] + [w.replace("world-", "") for w in worlds], rows)
            + "\n" + "\n".join(f"- {c}" for c in checks) + "\n")
