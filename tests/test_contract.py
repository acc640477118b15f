"""The predict contract at every boundary, tried as a plugin author and a hostile user would: a plugin
installed through a real entry point (a package and its ``*.dist-info`` on ``sys.path``) whose answers
are all ones, whose rows do not sum to one, whose ``fit`` raises, or that fails to import; stored
weights tampered with; bad seeds and numbers. Each is refused with one line naming the reasoner (or
the argument) at the boundary the user meets: ``kb.ask``, joint ask, ``infer``, ``linkkb ask``,
``linkkb train``, ``evaluate``, the service and loading a stored model."""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from linkkb.app.cli import main
from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import DataFormatError, Observation, QueryError, Role, Schema, write_jsonl
from linkkb.reasoners.contract import ReasonerFailure, probe_queries
from linkkb.reasoners.registry import Registry

registry_module = sys.modules["linkkb.reasoners.registry"]

HOSTILE = '''
import numpy as np
from linkkb.reasoners.base import normalise_rows
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.simple import Prior

class Ones(Prior):
    name = "hostile-ones"
    description = "answers 1 for every value"
    def predict(self, queries):
        return np.ones((len(queries), self.schema.n_values))

class Twice(Prior):
    name = "hostile-twice"
    description = "right support, rows summing to two"
    def predict(self, queries):
        return 2 * super().predict(queries)

class Negative(Prior):
    name = "hostile-negative"
    description = "a negative probability balanced by a larger one"
    def predict(self, queries):
        p = super().predict(queries)
        support = p > 0
        first = support.argmax(1)
        rows = np.arange(len(p))
        second = np.where(support.sum(1) > 1, (p * (np.arange(p.shape[1]) != first[:, None])).argmax(1), first)
        p[rows, first] -= 0.5
        p[rows, second] += 0.5
        return p

class Nan(Prior):
    name = "hostile-nan"
    description = "NaN on one query"
    def predict(self, queries):
        p = super().predict(queries)
        p[-1, :] = np.nan
        return p

class FailFit(Prior):
    name = "hostile-failfit"
    description = "fit raises"
    def fit(self, train, valid=None, seed=0, progress=False):
        raise ValueError("the plugin cannot fit this")

@hookimpl
def linkkb_reasoners():
    return [Ones, Twice, Negative, Nan, FailFit]
'''
BROKEN_IMPORT = "import a_dependency_that_is_not_installed  # noqa\n"


SCHEMA = Schema([Role("tool", ("drill", "hammer", "saw", "wrench")), Role("place", ("dock", "pegboard", "toolbox")),
                 Role("shelf", ("top", "bottom"))], name="tools")


def tools(n_objects: int = 24) -> list[Observation]:
    out = []
    for i in range(2 * n_objects):
        tool = ["drill", "hammer", "saw", "wrench"][(i // 2) % 4]
        place = {"drill": "dock", "hammer": "pegboard", "saw": "pegboard", "wrench": "toolbox"}[tool]
        shelf = ["top", "bottom"][i % 2]
        out.append(Observation.make({"tool": tool, "place": place, "shelf": shelf}, object_id=f"o{i // 2}",
                                    instance_id=f"i{i}"))
    return out


@pytest.fixture
def hostile(tmp_path, monkeypatch) -> Registry:
    """The hostile distribution installed (entry points ``hostile`` and ``broken-import``) and a fresh
    process-wide registry that finds it, as a new process would."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "hostile_plugin.py").write_text(textwrap.dedent(HOSTILE))
    (site / "hostile_broken.py").write_text(BROKEN_IMPORT)
    info = site / "hostile-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: hostile\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[linkkb.reasoners]\nhostile = hostile_plugin\n"
                                           "broken-import = hostile_broken\n")
    monkeypatch.syspath_prepend(str(site))
    fresh = Registry()
    monkeypatch.setattr(registry_module, "_REGISTRY", fresh)
    yield fresh
    for m in ("hostile_plugin", "hostile_broken"):
        sys.modules.pop(m, None)


@pytest.fixture
def tool_kb() -> KnowledgeBase:
    kb = KnowledgeBase(SCHEMA)
    kb.observe(tools())
    return kb


@pytest.fixture
def tool_file(tmp_path) -> Path:
    write_jsonl(tmp_path / "tools.jsonl", tools())
    return tmp_path / "tools.jsonl"


def error_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


BROKEN = {"hostile-ones": "not candidates of the query", "hostile-twice": "do not sum to one",
          "hostile-negative": "negative probabilities", "hostile-nan": "NaN or infinite"}


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_a_broken_answer_is_refused_at_training_naming_the_reasoner(hostile, tool_kb, name):
    """``train`` checks the validation answers and the probe queries, so it never keeps such a model."""
    with pytest.raises(ReasonerFailure, match=f"reasoner '{name}' failed in predict: .*{BROKEN[name]}"):
        tool_kb.train(name)
    assert tool_kb.training(name) == {}


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_a_broken_answer_is_refused_by_ask_joint_ask_and_infer(hostile, tool_kb, name):
    """An answer that reaches the KB by another road (a model object given directly) is refused at
    every verb that answers."""
    model = hostile.get(name)(tool_kb.schema).fit(tool_kb.dataset())
    for call in (lambda: tool_kb.ask({"tool": "drill"}, "place", reasoner=model),
                 lambda: tool_kb.ask({"tool": "drill"}, ["place", "shelf"], reasoner=model),
                 lambda: tool_kb.ask_many([({"tool": "saw"}, "shelf"), ({}, "place")], reasoner=model)):
        with pytest.raises(ReasonerFailure, match=f"'{name}' failed in predict: .*{BROKEN[name]}"):
            call()
    kb = KnowledgeBase(SCHEMA)
    kb.observe([{"tool": "drill", "place": "dock"}, {"tool": "saw", "shelf": "top"}])
    with pytest.raises(ReasonerFailure, match=f"'{name}'"):
        kb.infer(roles=("place", "shelf"), reasoner=model)


def test_linkkb_ask_with_all_ones_rows_is_one_error_line(hostile, tool_file, capsys):
    code = main(["ask", "tool=drill", "--target", "place", "--reasoner", "hostile-ones", "--data", str(tool_file),
                 "--schema", "infer"])
    out, err = capsys.readouterr()
    assert code == 2 and "1.000" not in out
    last = error_lines(err)[-1]
    assert last.startswith("error: reasoner 'hostile-ones' failed in predict:") and "Traceback" not in err


def test_linkkb_train_does_not_store_a_model_that_breaks_the_contract(hostile, tool_file, tmp_path, capsys):
    assert main(["import", str(tool_file), "--kb", str(tmp_path / "kb"), "--schema", "infer"]) == 0
    capsys.readouterr()
    code = main(["train", "--kb", str(tmp_path / "kb"), "--reasoner", "hostile-twice", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "error: reasoner 'hostile-twice' failed in predict" in err
    assert not (tmp_path / "kb" / "models" / "hostile-twice").exists()


@pytest.mark.parametrize("command", ["ask", "train"])
def test_a_failing_fit_is_one_error_line_naming_the_plugin(hostile, tool_file, tmp_path, capsys, command):
    args = (["ask", "tool=drill", "--target", "place"] if command == "ask" else
            ["train", "--out", str(tmp_path / "m"), "--no-progress"])
    code = main(args + ["--reasoner", "hostile-failfit", "--data", str(tool_file), "--schema", "infer"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert error_lines(err)[-1] == ("error: reasoner 'hostile-failfit' failed in fit: ValueError: "
                                    "the plugin cannot fit this")
    assert not (tmp_path / "m").exists()


@pytest.mark.parametrize("command", ["ask", "train"])
def test_a_plugin_that_failed_to_import_is_refused_before_any_training(hostile, tool_file, tmp_path, capsys,
                                                                       command):
    args = (["ask", "tool=drill", "--target", "place"] if command == "ask" else
            ["train", "--out", str(tmp_path / "m"), "--no-progress"])
    code = main(args + ["--reasoner", "broken-import", "--data", str(tool_file), "--schema", "infer"])
    err = capsys.readouterr().err
    lines = error_lines(err)
    assert code == 2 and not any(line.startswith("training") for line in lines)
    assert lines[-1].startswith("error: reasoner 'broken-import' cannot be used: its plugin hostile:broken-import "
                                "failed to load: ModuleNotFoundError")


def test_evaluate_marks_a_reasoner_with_broken_answers_failed_never_nll_zero(hostile, tool_kb):
    from linkkb.reasoners.evaluation import evaluate

    res = evaluate(["hostile-ones", "hostile-twice", "prior"], data=tool_kb.dataset(), seeds=[0], progress=False)
    by_name = {r.name: r for r in res.reasoners}
    for name in ("hostile-ones", "hostile-twice"):
        assert by_name[name].status == "failed" and BROKEN[name] in by_name[name].error
        assert by_name[name].runs == []
    assert by_name["prior"].status == "ok" and by_name["prior"].runs[0].tasks["missing-one"].overall["nll"] > 0


def test_the_service_answers_a_broken_reasoner_with_an_error_naming_it(hostile, tool_kb):
    from fastapi.testclient import TestClient

    from linkkb.app.service import create_app

    with TestClient(create_app(tool_kb, reasoner="hostile-ones")) as c:
        r = c.post("/ask", json={"known": {"tool": "drill"}, "target": "place"})
    assert r.status_code == 500
    assert "reasoner 'hostile-ones' failed in predict" in r.json()["error"]


# ---- stored weights -------------------------------------------------------------------------------------

@pytest.mark.parametrize("tamper,why", [(lambda t: -t, "counts must be non-negative"),
                                        (lambda t: np.full_like(t, 1e308), "gives invalid answers")])
def test_tampered_cooccur_counts_are_refused_at_load_in_one_line(tool_file, tmp_path, capsys, tamper, why):
    from safetensors.numpy import load_file, save_file

    kbdir = tmp_path / "kb"
    assert main(["import", str(tool_file), "--kb", str(kbdir), "--schema", "infer"]) == 0
    assert main(["train", "--kb", str(kbdir), "--reasoner", "cooccur", "--no-progress"]) == 0
    weights = kbdir / "models" / "cooccur" / "weights.safetensors"
    save_file({k: tamper(v) for k, v in load_file(str(weights)).items()}, str(weights))
    capsys.readouterr()
    code = main(["ask", "tool=drill", "--target", "place", "--kb", str(kbdir), "--reasoner", "cooccur"])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = error_lines(err)
    assert len(lines) == 1 and lines[0].startswith("error: ") and why in lines[0] and "cooccur" in lines[0]


def test_the_probe_queries_ask_every_role_and_every_value(tool_kb):
    batch = probe_queries(tool_kb.schema)
    sch = tool_kb.schema
    assert sorted(set(batch.target.tolist())) == list(range(sch.n_roles))
    known = {int(v) for row in batch.known_lists() for v in row}
    assert known == set(range(sch.n_values))


# ---- numeric arguments ----------------------------------------------------------------------------------

@pytest.mark.parametrize("argv,what", [(["train", "--seed", "-1"], "--seed"), (["train", "--seed", "x"], "--seed"),
                                       (["ask", "tool=drill", "--target", "place", "--seed", "1.5"], "--seed"),
                                       (["ask", "tool=drill", "--target", "place", "--top", "0"], "--top"),
                                       (["evaluate", "--k-max", "-3"], "--k-max"),
                                       (["serve", "--port", "70000"], "--port")])
def test_numeric_command_line_arguments_are_one_line(argv, what, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and "Traceback" not in err
    assert f"error: argument {what}:" in error_lines(err)[-1]


def test_evaluate_refuses_negative_seeds_in_one_line(capsys):
    assert main(["evaluate", "--seeds", "-1", "--reasoners", "prior"]) == 2
    assert error_lines(capsys.readouterr().err)[-1].startswith("error: seeds must be whole numbers from 0 to")


@pytest.mark.parametrize("options,message", [({"seed": "x"}, "seed must be a whole number, not str 'x'"),
                                             ({"seed": -1}, "seed must be >= 0"),
                                             ({"seed": 2.0}, "seed must be a whole number"),
                                             ({"seed": True}, "seed must be a whole number"),
                                             ({"valid": 1.5}, "valid (the validation fraction) must be"),
                                             ({"holdout": float("nan")}, "holdout (the test fraction) must be a finite")])
def test_python_train_validates_its_numbers(tool_kb, options, message):
    with pytest.raises(DataFormatError) as e:
        tool_kb.train("cooccur", **options)
    assert message in str(e.value)


@pytest.mark.parametrize("top_k", [0, -2, "3", 2.5])
def test_python_ask_and_infer_validate_their_numbers(tool_kb, top_k):
    with pytest.raises(QueryError, match="top_k must be"):
        tool_kb.ask({"tool": "drill"}, "place", reasoner="prior", top_k=top_k)
    with pytest.raises(QueryError, match="batch_size must be"):
        tool_kb.infer(roles="shelf", reasoner="prior", batch_size=top_k)


def test_python_evaluate_validates_seeds(tool_kb):
    from linkkb.reasoners.evaluation import evaluate

    for seeds in (-1, [0, -4], ["a"], "x-y"):
        with pytest.raises(DataFormatError, match="seed"):
            evaluate(["prior"], data=tool_kb.dataset(), seeds=seeds, progress=False)


@pytest.mark.parametrize("config,message", [({"epochs": "x"}, "config 'epochs' must be int, not str 'x'"),
                                            ({"lr": True}, "config 'lr' must be float, not bool True"),
                                            ({"search": [1]}, "config 'search' must be dict")])
def test_a_torch_reasoners_loop_settings_are_typed(tool_file, tmp_path, capsys, config, message):
    """The loop's settings are a typed dataclass (``LoopConfig``): a value of the wrong type given on
    the command line is one line when the reasoner is made, before any training."""
    import dataclasses

    from linkkb.reasoners.loop_config import LOOP_DEFAULTS, LoopConfig

    assert LOOP_DEFAULTS == dataclasses.asdict(LoopConfig())
    (key, value), = config.items()
    code = main(["train", "--out", str(tmp_path / "m"), "--reasoner", "logreg", "--data", str(tool_file),
                 "--schema", "infer", "--no-progress", "--set", f"{key}={json.dumps(value)}"])
    lines = error_lines(capsys.readouterr().err)
    assert code == 2 and lines[-1].startswith("error: logreg: ") and message in lines[-1]
    assert not (tmp_path / "m").exists()
