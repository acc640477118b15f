"""The CLI end to end: --help everywhere, train -> ask with a model folder, clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from linkkb.app.cli import build_parser, main
from linkkb.app.commands import COMMANDS


def test_help_everywhere(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    sub = build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert len(sub) == len(COMMANDS)
    for name in sub:
        with pytest.raises(SystemExit) as e:
            main([name, "--help"])
        assert e.value.code == 0
        assert "usage: linkkb " + name in capsys.readouterr().out


def _tiny(tmp_path: Path) -> Path:
    rows = []
    for i in range(40):
        tool = ["drill", "hammer", "saw", "wrench"][i % 4]
        place = {"drill": "dock", "hammer": "pegboard", "saw": "pegboard", "wrench": "toolbox"}[tool]
        rows.append({"object_id": i // 2, "instance_id": i,
                     "properties": [["tool", tool], ["state", "ok" if i % 3 else "worn"], ["place", place]]})
    p = tmp_path / "tools.jsonl"
    p.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return p


def test_train_then_ask_with_the_model(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    data = _tiny(tmp_path)
    model = tmp_path / "model"
    assert main(["train", "--reasoner", "cooccur", "--data", str(data), "--schema", "infer",
                 "--out", str(model), "--no-progress"]) == 0
    assert (model / "config.json").exists() and (model / "weights.safetensors").exists()
    capsys.readouterr()
    assert main(["ask", "tool=hammer", "--target", "place", "--model", str(model), "--data", str(data),
                 "--schema", "infer", "--json"]) == 0
    dist = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert dist["values"][0] == "pegboard" and dist["reasoner"] == "cooccur"
    assert sum(dist["probs"]) <= 1.0 + 1e-9


def test_bad_value_gives_a_suggestion_not_a_traceback(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    data = _tiny(tmp_path)
    code = main(["ask", "tool=hamer", "--target", "place", "--reasoner", "prior", "--data", str(data),
                 "--schema", "infer"])
    err = capsys.readouterr().err
    assert code == 2 and "unknown value 'hamer'" in err and "did you mean 'hammer'" in err
    assert "Traceback" not in err


def test_missing_model_folder_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    data = _tiny(tmp_path)
    code = main(["ask", "tool=saw", "--target", "place", "--model", str(tmp_path / "nope"), "--data", str(data),
                 "--schema", "infer"])
    assert code == 2 and "does not exist" in capsys.readouterr().err


def test_unknown_reasoner_suggests(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    data = _tiny(tmp_path)
    code = main(["train", "--reasoner", "coocur", "--data", str(data), "--schema", "infer",
                 "--out", str(tmp_path / "m")])
    assert code == 2 and "did you mean 'cooccur'" in capsys.readouterr().err
