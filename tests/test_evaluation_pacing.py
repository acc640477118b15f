"""Evaluation as a user meets it: a line per finished run saying what the rest would cost, results
written as each run finishes, Ctrl-C keeping (and printing) what finished, and a time budget."""

from __future__ import annotations

import json
import sys
import time

import pytest

from linkkb.app.cli import main
from linkkb.ontology import Observation, write_jsonl
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.registry import Registry
from linkkb.reasoners.simple import Prior

registry_module = sys.modules["linkkb.reasoners.registry"]


class Interrupted(Prior):
    """Ctrl-C arrives while this reasoner trains on seed 1."""

    name = "pace-interrupted"
    description = "raises KeyboardInterrupt in fit on seed 1 (tests only)"

    def fit(self, train, valid=None, seed=0, progress=False):
        if seed == 1:
            raise KeyboardInterrupt
        return super().fit(train, valid, seed, progress)


class Slow(Prior):
    """Takes one second to fit."""

    name = "pace-slow"
    description = "sleeps 1 s in fit (tests only)"

    def fit(self, train, valid=None, seed=0, progress=False):
        time.sleep(1.0)
        return super().fit(train, valid, seed, progress)


class _Plugin:
    @hookimpl
    def linkkb_reasoners(self):
        return [Interrupted, Slow]


@pytest.fixture
def paced(monkeypatch):
    fresh = Registry()
    fresh.register(_Plugin(), name="tests:pacing")
    monkeypatch.setattr(registry_module, "_REGISTRY", fresh)


@pytest.fixture
def tools(tmp_path):
    obs = [Observation.make({"tool": t, "place": {"drill": "dock", "saw": "pegboard"}[t]}, object_id=f"o{i // 2}")
           for i, t in enumerate(["drill", "saw"] * 30)]
    write_jsonl(tmp_path / "tools.jsonl", obs)
    return tmp_path / "tools.jsonl"


def test_each_finished_run_is_reported_and_written(paced, tools, tmp_path, capsys):
    out = tmp_path / "res.json"
    assert main(["evaluate", "--reasoners", "prior,cooccur", "--seeds", "0-1", "--data", str(tools),
                 "--schema", "infer", "--json", str(out)]) == 0
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if x.startswith("[")]
    assert [x.split(":")[0] for x in lines] == ["[1/4] prior seed 0", "[2/4] cooccur seed 0", "[3/4] prior seed 1",
                                                "[4/4] cooccur seed 1"]
    assert "MRR" in lines[0] and "the other 3 runs would take about" in lines[0]
    assert lines[-1].endswith("nothing left")
    res = json.loads(out.read_text())
    assert (res["planned_runs"], res["finished_runs"], res["stopped"]) == (4, 4, None)


def test_an_interrupted_evaluation_keeps_and_prints_what_finished(paced, tools, tmp_path, capsys):
    out = tmp_path / "res.json"
    code = main(["evaluate", "--reasoners", "prior,pace-interrupted", "--seeds", "0-2", "--data", str(tools),
                 "--schema", "infer", "--json", str(out)])
    stdout, err = capsys.readouterr()
    assert code == 130
    assert "interrupted after 3 of 6 runs" in err           # prior 0, interrupted 0, prior 1
    assert "partial results: 3 of 6 runs finished (interrupted)" in stdout
    assert "prior" in stdout and "pace-interrupted" in stdout   # the table of what finished
    res = json.loads(out.read_text())
    runs = {r["name"]: [x["seed"] for x in r["runs"]] for r in res["reasoners"]}
    assert runs == {"prior": [0, 1], "pace-interrupted": [0]} and res["stopped"] == "interrupted"


def test_a_budget_stops_before_a_run_that_would_pass_it_and_says_what_the_rest_costs(paced, tools, capsys):
    from linkkb.harness import evaluate

    lines: list[str] = []
    res = evaluate(reasoners=["pace-slow"], seeds=[0, 1, 2, 3], data=[str(tools)], schema="infer",
                   budget_s=1.5, report=lines.append)
    assert (res.stopped, res.finished_runs, res.planned_runs) == ("budget", 1, 4)
    assert [r.seed for r in res.get("pace-slow").runs] == [0]
    stop = lines[-1]
    assert stop.startswith("stopped at the budget of 1.5 s after 1 of 4 runs")
    assert "the other 3 runs would take about" in stop
    assert "partial results: 1 of 4 runs finished (stopped at the time budget)" in res.report()


def test_python_evaluate_returns_the_runs_that_finished_on_ctrl_c(paced, tools):
    from linkkb.harness import evaluate

    seen: list[int] = []
    res = evaluate(reasoners=["prior", "pace-interrupted"], seeds=[0, 1], data=[str(tools)], schema="infer",
                   on_result=lambda partial: seen.append(partial.finished_runs))
    assert res.stopped == "interrupted" and res.finished_runs == 3 and seen == [1, 2, 3]
