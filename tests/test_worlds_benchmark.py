"""``benchmarks/worlds.py --quick``: the family benchmark runs end to end (CI-sized) and its tables
and JSON hold what they claim (ratios to bayes, NLL, ECE, known-k, the learning curve). The tables'
logic is the product's (``linkkb.reasoners.evaluation.families``); the scripts run as commands."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from linkkb.reasoners.evaluation import families as bench

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def run_script(name: str, *args: str) -> subprocess.CompletedProcess:
    """``python benchmarks/NAME args...``, as a user runs it."""
    return subprocess.run([sys.executable, str(BENCHMARKS / name), *args], capture_output=True, text=True,
                          timeout=900)


def test_quick_run_prints_every_table_and_json(tmp_path):
    out = tmp_path / "r.json"
    proc = run_script("worlds.py", "--quick", "--known-k", "--curve", "--json", str(out), "--out", str(tmp_path / "r.txt"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = proc.stdout
    for piece in ("MRR / bayes MRR per world", "median MRR/bayes", "median NLL", "median ECE %",
                  "known-k: MRR (%) per k", "learning curve", "N=10", "N=20", "world-0", "world-1"):
        assert piece in text, piece
    data = json.loads(out.read_text())
    w0 = data["worlds"]["world-0"]
    assert w0["bayes"]["status"] == "ok" and w0["cooccur"]["mrr"] <= w0["bayes"]["mrr"] + 0.02
    assert {"mrr", "nll", "ece", "train_s", "per_k"} <= set(w0["cooccur"])
    assert set(data["curve"]["world-0"]) == {"10", "20"}
    assert (tmp_path / "r.txt").read_text().startswith("worlds benchmark: family dev")


def test_summary_uses_ratio_to_bayes_and_reports_failures():
    results = {"world-1": {"_info": {}, "bayes": {"status": "ok", "mrr": 0.8, "nll": 0.5, "ece": 0.02, "train_s": 0},
                           "a": {"status": "ok", "mrr": 0.6, "nll": 1.0, "ece": 0.05, "train_s": 2.0},
                           "b": {"status": "failed", "error": "boom"}},
               "world-2": {"_info": {}, "bayes": {"status": "ok", "mrr": 0.5, "nll": 0.5, "ece": 0.01, "train_s": 0},
                           "a": {"status": "ok", "mrr": 0.45, "nll": 0.75, "ece": 0.03, "train_s": 4.0},
                           "b": {"status": "ok", "mrr": 0.5, "nll": 0.5, "ece": 0.0, "train_s": 1.0}}}
    text = bench.family_tables(results, ["a", "b"])
    row = next(line for line in text.splitlines() if line.startswith("a "))
    assert "0.825" in row and "0.750" in row          # median of 0.75 and 0.9; min 0.75
    assert "1.750" in row                             # median NLL / bayes of 2.0 and 1.5
    assert "failed" in text and "1/2" in text


def test_merge_joins_chunks_and_refuses_runs_of_other_data(tmp_path):
    """Chunks of a long family run (other worlds, or other reasoners on the same worlds) print as one table."""
    def run(ok_bayes: float, reasoner: str, worlds: dict) -> dict:
        return {"seed": 0, "reasoners": [reasoner], "worlds": {
            w: {"_info": {"observations": 10}, "bayes": {"status": "ok", "mrr": ok_bayes, "nll": 0.5, "ece": 0.0, "train_s": 0},
                reasoner: {"status": "ok", "mrr": m, "nll": 1.0, "ece": 0.0, "train_s": 1.0,
                           "per_k": {"3": m, "4": m}}} for w, m in worlds.items()}}
    a, b, c, d = (tmp_path / f"{n}.json" for n in "abcd")
    a.write_text(json.dumps(run(0.8, "link-ae", {"world-100": 0.4, "world-101": 0.6})))
    b.write_text(json.dumps(run(0.8, "link-ar", {"world-100": 0.8, "world-101": 0.4})))
    proc = run_script("worlds.py", "--merge", str(a), str(b), "--out", str(tmp_path / "m.txt"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = proc.stdout
    assert "2 worlds" in text and "link-ae" in text and "link-ar" in text
    row = next(line for line in text.splitlines() if line.startswith("world-100 "))
    assert "0.500" in row and "1.000" in row             # 0.4 / 0.8 and 0.8 / 0.8, side by side
    assert row.split()[2:4] == ["44", "11"]               # world-100's objects and objects per class, from its seed
    assert "k=3" in text                                  # per-k keys from JSON strings work
    band = next(line for line in text.splitlines() if line.startswith("9-20"))
    assert band.split()[1:4] == ["2", "0.625", "0.750"]   # worlds 100 and 101: 11 and 9 objects a class
    merged = tmp_path / "ab.json"                         # a merged file merges again (one more chunk)
    assert run_script("worlds.py", "--merge", str(a), str(b), "--json", str(merged)).returncode == 0
    d.write_text(json.dumps(run(0.8, "lca", {"world-101": 0.7})))
    again = run_script("worlds.py", "--merge", str(merged), str(d))
    assert again.returncode == 0 and "lca" in again.stdout and "link-ar" in again.stdout
    c.write_text(json.dumps(run(0.7, "logreg", {"world-100": 0.5})))
    with pytest.raises(SystemExit, match="bayes differs on world-100"):
        bench.merge([str(a), str(c)])


def test_known_k_paired_differences_are_per_world():
    # two worlds where link-ar is 2 points above at k=3 and one below at k=4, and a world with no k=1 sample
    ae = [{1: float("nan"), 3: 0.70, 4: 0.70}, {1: 0.50, 3: 0.60, 4: 0.80}]
    ar = [{1: float("nan"), 3: 0.72, 4: 0.69}, {1: 0.55, 3: 0.62, 4: 0.79}]
    results = {f"world-{i}": {"link-ae": {"per_k": a}, "link-ar": {"per_k": r}} for i, (a, r) in enumerate(zip(ae, ar))}
    text = bench.paired_k_table(results, list(results), [1, 3, 4])
    rows = {line.split()[0]: line.split() for line in text.splitlines() if line.startswith("k=")}
    assert rows["k=3"][1] == "+2.0" and rows["k=3"][-3:] == ["2", "of", "2"]
    assert rows["k=4"][1] == "-1.0" and rows["k=4"][-3:] == ["0", "of", "2"]
    assert rows["k=1"][1] == "+5.0" and rows["k=1"][-3:] == ["1", "of", "1"]     # the NaN world is left out


def test_ece_floor_measures_the_exact_posterior_on_fresh_test_sets():
    proc = run_script("ece_floor.py", "--family", "dev", "--worlds", "0", "--draws", "3")
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = proc.stdout
    row = next(line.split() for line in text.splitlines() if line.startswith("world-0"))
    values = [float(v) for v in row[2:]]
    assert len(values) == 10 and all(0 < v < 100 for v in values)
    assert "fresh test sets: the exact posterior's family-median ECE is" in text and "of 3 draws" in text


def test_recipe_check_counts_worlds_and_names_the_shortfall():
    def m(mrr: float) -> dict:
        return {"status": "ok", "mrr": mrr, "nll": 1.0, "ece": 0.0, "train_s": 1.0}

    results = {"world-1": {"bayes": m(0.9), "link-ae": m(0.80), "link-ae-paper": m(0.75)},
               "world-2": {"bayes": m(0.9), "link-ae": m(0.70), "link-ae-paper": m(0.72)},
               "household": {"bayes": m(0.9), "link-ae": m(0.85), "link-ae-paper": m(0.85)}}
    text = bench.recipe_check(results, ["link-ae", "link-ae-paper"])
    assert "link-ae >= link-ae-paper: 2 of 3 worlds" in text
    assert "world-2 -0.020" in text and "world-1" not in text.split("short:")[1]
    assert "+0.015" in text                            # median of +0.05 and -0.02 over the generated worlds
    assert bench.recipe_check(results, ["link-ae"]) == ""  # no recipe row, no check
    for w, mrr in (("world-1", 0.76), ("world-2", 0.73), ("household", 0.80)):
        results[w]["link-ar"] = m(mrr)
    text = bench.recipe_check(results, ["link-ae", "link-ar", "link-ae-paper"])
    assert "link-ar >= link-ae-paper: 2 of 3 worlds" in text and "household -0.050" in text


def test_nll_floor_learner_is_consistent_and_pays_for_few_objects():
    """The told-everything learner of ``benchmarks/nll_floor.py`` draws the world's own observations,
    tends to the exact posterior as training objects grow, and pays for few of them."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import nll_floor
    finally:
        sys.path.remove(str(BENCHMARKS))
    from linkkb.ontology.generators.family import generate_world
    from linkkb.reasoners.evaluation.queries import make_splits, missing_one_queries
    from linkkb.reasoners.registry import create

    def ratio(world) -> float:
        rec = nll_floor.recorded_world(world)
        assert rec.observations == world.observations and len(rec.records) == world.shape.n_objects
        train, valid, test = rec.split(0)
        objects = {int(o) for o in set(train.object_ids.tolist())}
        model = nll_floor.EstimatedPosterior(nll_floor.fit_tables(rec, objects, 1.0, 2.0), train.schema)
        q = missing_one_queries(make_splits(train, test, valid))
        bayes = nll_floor.score(create("bayes", train.schema, world=world.spec), q, train.schema)
        return nll_floor.score(model, q, train.schema)["nll"] / bayes["nll"]

    many = ratio(generate_world(3, objects_per_class=120, instances_per_object=3))
    few = ratio(generate_world(3))
    assert 1.0 < many < 1.12, many
    assert few > many + 0.15, (few, many)


def test_merge_over_seeds_averages_what_every_seed_scored(tmp_path):
    def m(mrr: float, nll: float = 1.0) -> dict:
        return {"status": "ok", "mrr": mrr, "nll": nll, "ece": 0.05, "train_s": 2.0}

    runs = {0: {"world-1": {"bayes": m(0.9, 0.5), "link-ae": m(0.80, 1.0), "logreg": m(0.70)},
                "world-2": {"bayes": m(0.8), "link-ae": m(0.60)}},
            1: {"world-1": {"bayes": m(0.7, 0.7), "link-ae": m(0.60, 2.0), "logreg": m(0.75)}}}
    files = []
    for seed, worlds in runs.items():
        f = tmp_path / f"s{seed}.json"
        f.write_text(json.dumps({"seed": seed, "reasoners": ["link-ae", "logreg"], "worlds": worlds}))
        files.append(str(f))
    results, reasoners, seeds = bench.merge_over_seeds(files)
    assert seeds == [0, 1] and reasoners == ["link-ae", "logreg"]
    assert list(results) == ["world-1"]                       # world-2 has no seed-1 run
    w1 = results["world-1"]
    assert w1["link-ae"]["mrr"] == pytest.approx(0.70) and w1["link-ae"]["nll"] == pytest.approx(1.5)
    assert w1["bayes"]["mrr"] == pytest.approx(0.80) and w1["logreg"]["seeds"] == 2
    assert "link-ae: 1 of 1 worlds (world-1)" in bench.logreg_check(results, reasoners)   # 0.70 < 0.725
    proc = run_script("worlds.py", "--merge", *files)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "mean over split and training seeds 0, 1" in proc.stdout
