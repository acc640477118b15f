"""The KB folder as a robot's working memory: train --kb stores a model, ask --kb answers with it
without retraining and says when it is stale, bayes on the built-in world, queries checked first,
atomic files (exports, kb.json, models) and unknown export formats."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import linkkb.models.fitting as training
from linkkb.app.cli import main
from linkkb.knowledge_base import KnowledgeBase, StaleModelWarning
from linkkb.ontology import DataFormatError, ModelError, Observation, QueryError, write_jsonl
from linkkb.io.sources import builtin_observations
from tool_world import import_tools, tools


@pytest.fixture
def kbdir(tmp_path, capsys) -> Path:
    """A KB folder holding the tool world."""
    folder = import_tools(tmp_path, tools())
    capsys.readouterr()
    return folder


def _ask_json(capsys, *argv: str) -> tuple[dict, str]:
    assert main(["ask", *argv, "--json"]) == 0
    cap = capsys.readouterr()
    return json.loads(cap.out.strip().splitlines()[-1]), cap.err


def test_train_kb_stores_the_model_and_ask_kb_uses_it_without_training(kbdir, capsys, monkeypatch):
    assert main(["train", "--kb", str(kbdir), "--reasoner", "cooccur", "--no-progress"]) == 0
    out = capsys.readouterr().out
    model = kbdir / "models" / "cooccur"
    assert {p.name for p in model.iterdir()} == {"config.json", "weights.safetensors", "trained_on.json"}
    trained_on = json.loads((model / "trained_on.json").read_text())
    assert trained_on["observations"] == 60
    # all data but a 10% validation split of the 30 objects (3 objects, 6 observations); no test split
    assert (trained_on["info"]["train"], trained_on["info"]["valid"], trained_on["info"]["holdout"]) == (54, 6, 0)
    assert "holdout" not in out

    def no_training(*a, **k):
        raise AssertionError("ask --kb must not train when the folder holds a model")

    monkeypatch.setattr(training, "fit", no_training)
    dist, err = _ask_json(capsys, "tool=hammer", "--target", "place", "--kb", str(kbdir), "--reasoner", "cooccur")
    assert dist["reasoner"] == "cooccur" and dist["values"][0] == "pegboard"
    assert "training" not in err and "warning" not in err


def test_ask_kb_says_when_the_model_is_stale(kbdir, tmp_path, capsys):
    assert main(["train", "--kb", str(kbdir), "--reasoner", "prior", "--no-progress"]) == 0
    write_jsonl(tmp_path / "more.jsonl", tools(3, prefix="new-"))
    assert main(["import", str(tmp_path / "more.jsonl"), "--kb", str(kbdir)]) == 0
    capsys.readouterr()
    _, err = _ask_json(capsys, "tool=saw", "--target", "place", "--kb", str(kbdir), "--reasoner", "prior")
    assert "warning: the stored prior model was trained on 60 observations" in err
    assert "now 66" in err and f"linkkb train --kb {kbdir} --reasoner prior" in err
    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        assert kb.model_status("prior")["stale"] is True
        with pytest.warns(StaleModelWarning):
            kb.reasoner("prior")


def test_ask_kb_without_a_stored_model_trains_one_and_says_so(kbdir, capsys):
    dist, err = _ask_json(capsys, "tool=drill", "--target", "place", "--kb", str(kbdir), "--reasoner", "cooccur")
    assert dist["values"][0] == "dock"
    assert f"no stored cooccur model in {kbdir}" in err and "training cooccur on 60 observations" in err
    assert not (kbdir / "models" / "cooccur").exists()          # ask never writes the folder


def test_holdout_is_kept_out_and_reported(kbdir, capsys):
    assert main(["train", "--kb", str(kbdir), "--reasoner", "cooccur", "--holdout", "--no-progress"]) == 0
    out = capsys.readouterr().out
    info = json.loads((kbdir / "models" / "cooccur" / "trained_on.json").read_text())["info"]
    # 30 objects: train round(0.75 * 30) = 22, valid round(0.1 * 30) = 3, holdout the other 5; 2 obs each
    assert (info["train"], info["valid"], info["holdout"]) == (44, 6, 10)
    line = next(ln for ln in out.splitlines() if ln.startswith("holdout (test)"))
    assert f"{info['holdout_mrr']:.3f}" in line and 0.5 < info["holdout_mrr"] <= 1.0


def test_train_data_out_fits_on_all_data_not_the_70_percent(tmp_path, capsys):
    write_jsonl(tmp_path / "tools.jsonl", tools())
    assert main(["train", "--reasoner", "prior", "--data", str(tmp_path / "tools.jsonl"), "--schema", "infer",
                 "--out", str(tmp_path / "m"), "--no-progress"]) == 0
    info = json.loads((tmp_path / "m" / "trained_on.json").read_text())["info"]
    assert (info["train"], info["valid"], info["holdout"]) == (54, 6, 0)


def test_query_is_checked_before_anything_trains(monkeypatch, capsys):
    def no_training(*a, **k):
        raise AssertionError("trained before the query was checked")

    monkeypatch.setattr(training, "fit", no_training)
    assert main(["ask", "class=cupp", "--target", "room"]) == 2                 # default link-ar
    assert "unknown value 'cupp' for role 'class'; did you mean 'cup'?" in capsys.readouterr().err
    assert main(["ask", "class=cup class=bowl", "--target", "room", "--reasoner", "cooccur"]) == 2
    assert "role 'class' is single-valued but the query knows 'bowl' and 'cup'" in capsys.readouterr().err


def test_model_folder_for_another_reasoner_is_refused(kbdir, tmp_path, capsys):
    assert main(["train", "--kb", str(kbdir), "--reasoner", "prior", "--out", str(tmp_path / "m"),
                 "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["ask", "tool=saw", "--target", "place", "--kb", str(kbdir), "--model", str(tmp_path / "m"),
                 "--reasoner", "cooccur"]) == 2
    assert f"{tmp_path / 'm'} holds a 'prior' model, not 'cooccur'" in capsys.readouterr().err


def test_bayes_answers_through_ask_and_kb_train_on_the_builtin_world(capsys):
    kb = KnowledgeBase("link")
    kb.observe(builtin_observations())
    kb.train("bayes")
    d = kb.ask({"class": "cup", "material": "glass"}, target="room", reasoner="bayes")
    assert d.reasoner == "bayes" and d.best == "kitchen" and abs(sum(d.probs) - 1) < 1e-9
    dist, _ = _ask_json(capsys, "class=cup material=glass", "--target", "room", "--reasoner", "bayes", "--top", "30")
    assert dist["values"] == list(d.values) and dist["probs"] == pytest.approx(list(d.probs))


def test_all_nan_weights_are_refused(kbdir, capsys):
    from safetensors.numpy import load_file, save_file

    assert main(["train", "--kb", str(kbdir), "--reasoner", "cooccur", "--no-progress"]) == 0
    weights = kbdir / "models" / "cooccur" / "weights.safetensors"
    save_file({k: v * float("nan") for k, v in load_file(str(weights)).items()}, str(weights))
    capsys.readouterr()
    assert main(["ask", "tool=saw", "--target", "place", "--kb", str(kbdir), "--reasoner", "cooccur"]) == 2
    assert "hold NaN; the model is broken" in capsys.readouterr().err


# ---- atomic files -------------------------------------------------------------------------------------

def test_a_failed_export_keeps_the_last_good_file_and_leaves_no_temp(kbdir, monkeypatch):
    from linkkb.ontology.files import atomic_write

    def disk_fills_up(self, path, fmt, graphs):       # writes the first bytes, then the disk is full
        with atomic_write(path, binary=True) as f:
            f.write(b"<urn:half> <urn:written> ")
            raise OSError(28, "No space left on device")

    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        good = kb.export(kbdir.parent / "ex.nq")
        before = good.read_bytes()
        monkeypatch.setattr(type(kb.store), "dump", disk_fills_up)
        with pytest.raises(OSError, match="No space left"):
            kb.export(good)
    assert good.read_bytes() == before
    assert [p.name for p in good.parent.iterdir() if p.name.endswith(".tmp")] == []


@pytest.mark.parametrize("name", ["ex.jsonld", "ex.xyz", "ex"])
def test_unknown_export_format_is_an_error_listing_the_known_ones(kbdir, capsys, name):
    assert main(["export", str(kbdir.parent / name), "--kb", str(kbdir)]) == 2
    err = capsys.readouterr().err
    assert "known formats: nq, trig, ttl, nt, jsonl" in err and err.count("\n") == 1
    assert not (kbdir.parent / name).exists()


def test_jsonl_export_that_fails_leaves_no_tmp(kbdir, monkeypatch):
    import linkkb.ontology.jsonl as jsonl

    def boom(o):
        raise RuntimeError("disk gone")

    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        monkeypatch.setattr(jsonl, "observation_to_json", boom)
        with pytest.raises(RuntimeError):
            kb.export(kbdir.parent / "out.jsonl")
    assert sorted(p.name for p in kbdir.parent.iterdir()) == ["kb", "tools.jsonl"]


def test_kb_json_is_replaced_not_rewritten_in_place(kbdir, tmp_path):
    write_jsonl(tmp_path / "more.jsonl", tools(2, prefix="x"))
    # the old kb.json held open: its inode cannot be reused, and a write in place would show through it
    with open(kbdir / "kb.json", "rb") as old:
        before, inode = old.read(), os.fstat(old.fileno()).st_ino
        assert main(["import", str(tmp_path / "more.jsonl"), "--kb", str(kbdir)]) == 0
        old.seek(0)
        assert old.read() == before                                   # the old file was never written to
    assert os.stat(kbdir / "kb.json").st_ino != inode                # a new file renamed over the old
    assert (kbdir / "kb.json").read_bytes() != before
    assert json.loads((kbdir / "kb.json").read_text())["data_version"]
    assert [p.name for p in kbdir.iterdir() if p.name.endswith(".tmp")] == []


def test_read_only_kb_refuses_writes(kbdir):
    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        with pytest.raises(Exception, match="read-only"):
            kb.observe({"tool": "saw", "place": "pegboard"})


def test_bad_kb_paths(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(DataFormatError, match="is a file, not a KB folder"):
        KnowledgeBase(path=tmp_path / "f")
    with pytest.raises(DataFormatError, match="no knowledge base at"):
        KnowledgeBase(path=tmp_path / "none", read_only=True)
    with pytest.raises((QueryError, ModelError, DataFormatError)):
        KnowledgeBase("link").ask(5, target="room", reasoner="prior")


def test_infer_kb_writes_predictions_with_the_stored_model(kbdir, tmp_path, capsys, monkeypatch):
    rows = [{"object_id": f"q{i}", "properties": [["tool", "hammer"], ["state", "ok"]]} for i in range(3)]
    (tmp_path / "unplaced.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert main(["import", str(tmp_path / "unplaced.jsonl"), "--kb", str(kbdir)]) == 0
    assert main(["train", "--kb", str(kbdir), "--reasoner", "cooccur", "--no-progress"]) == 0
    capsys.readouterr()
    monkeypatch.setattr(training, "fit", lambda *a, **k: pytest.fail("infer --kb must use the stored model"))
    assert main(["infer", "--kb", str(kbdir), "--reasoner", "cooccur", "--roles", "place", "--objects",
                 "q0", "q1", "q2", "--top", "2"]) == 0
    assert capsys.readouterr().out.startswith("cooccur (")
    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        preds = kb.predictions()
    assert len(preds) == 6 and {p["values"][0] for p in preds if p["rank"] == 1} == {("place", "pegboard")}
