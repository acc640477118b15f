"""Models in a KB folder stay whole and honest: trains at once end with one complete model, a model
folder answers only under the reasoner it holds, and weights that overflow are refused on the torch
answer path as on the numpy one. Real processes and real model folders."""

from __future__ import annotations

import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from linkkb.store import folder as kbfolder
from linkkb.app.cli import main
from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import Dataset, ModelError, Observation, Query, ReasonerError, Role, Schema
from tool_world import import_tools, tools

LINKKB = [sys.executable, "-m", "linkkb.app.cli"]


@pytest.fixture
def kbdir(tmp_path, capsys) -> Path:
    """A KB folder holding the tool world without its state role."""
    folder = import_tools(tmp_path, tools(20, prefix="o", instance_prefix="i", states=False))
    capsys.readouterr()
    return folder


def _complete(folder: Path, reasoner: str) -> None:
    models = folder / "models"
    assert kbfolder.stored_models(folder) == [reasoner]
    assert sorted(p.name for p in (models / reasoner).iterdir()) == ["config.json", "trained_on.json",
                                                                     "weights.safetensors"]
    assert [p.name for p in models.iterdir()] == [reasoner]            # no lock files, no leftovers


def test_two_trains_at_once_both_succeed_and_leave_one_complete_model(kbdir):
    cmd = LINKKB + ["train", "--kb", str(kbdir), "--reasoner", "cooccur", "--no-progress"]
    for _ in range(3):
        procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
        for p in procs:
            out, err = p.communicate(timeout=300)
            assert p.returncode == 0, err
        _complete(kbdir, "cooccur")
        with KnowledgeBase(path=kbdir, read_only=True) as kb:
            assert kb.ask({"tool": "saw"}, target="place", reasoner="cooccur").best == "pegboard"


def test_many_model_writers_at_once_never_remove_each_others_work(kbdir):
    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        model = kb.train("cooccur", save=False)
        trained_on = kb.training("cooccur")
    errors: list[BaseException] = []

    def write() -> None:
        try:
            for _ in range(5):
                kbfolder.save_model(kbdir, model, trained_on)
        except BaseException as e:  # noqa: BLE001 - reported by the test
            errors.append(e)

    threads = [threading.Thread(target=write) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    _complete(kbdir, "cooccur")


def test_what_a_killed_writer_left_is_cleared_by_the_next_save(kbdir):
    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        model = kb.train("cooccur", save=False)
        trained_on = kb.training("cooccur")
    models = kbdir / "models"
    models.mkdir(exist_ok=True)
    (models / ".new-cooccur-dead").mkdir()                  # nobody holds its lock: its writer is gone
    (models / ".new-cooccur-dead" / "config.json").write_text("{")
    (models / ".old-cooccur-0123").mkdir()                  # a swap killed half way: the model moved aside
    (models / ".old-cooccur-0123" / "config.json").write_text("{}")
    kbfolder.recover(kbdir)
    assert sorted(p.name for p in models.iterdir()) == ["cooccur"]       # put back, the dead one removed
    kbfolder.save_model(kbdir, model, trained_on)
    _complete(kbdir, "cooccur")


def test_a_live_writers_folder_is_not_removed(kbdir, tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(kbdir / "models")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "holding\n"
        kbfolder.recover(kbdir)
        assert (kbdir / "models" / ".new-cooccur-live").is_dir()
    finally:
        holder.kill()
        holder.wait(timeout=30)
        holder.stdout.close()
    kbfolder.recover(kbdir)                                  # now its writer is gone
    assert not (kbdir / "models" / ".new-cooccur-live").exists()


HOLDER = """
import fcntl, os, sys, time
path = os.path.join(sys.argv[1], ".new-cooccur-live")
os.makedirs(path)
fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
fcntl.flock(fd, fcntl.LOCK_EX)
print("holding", flush=True)
time.sleep(600)
"""


def test_a_model_folder_holding_another_reasoner_is_refused_by_ask_infer_and_the_api(kbdir, capsys):
    assert main(["train", "--kb", str(kbdir), "--reasoner", "cooccur", "--no-progress"]) == 0
    shutil.copytree(kbdir / "models" / "cooccur", kbdir / "models" / "link-ae")
    capsys.readouterr()
    line = f"{kbdir / 'models' / 'link-ae'} holds a 'cooccur' model, not 'link-ae'"
    for argv in (["ask", "tool=saw", "--target", "place"], ["infer", "--roles", "place"]):
        assert main([*argv, "--kb", str(kbdir), "--reasoner", "link-ae"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"error: {line}"), err
    with KnowledgeBase(path=kbdir, read_only=True) as kb:
        with pytest.raises(ModelError, match="holds a 'cooccur' model"):
            kb.ask({"tool": "saw"}, target="place", reasoner="link-ae")
        with pytest.raises(ModelError, match="holds a 'cooccur' model"):
            kb.use(kbdir / "models" / "link-ae", reasoner="link-ae")      # what the service's /reload calls


SCHEMA = Schema([Role("class", ("cup", "bowl")), Role("room", ("kitchen", "bath"))], name="tiny")


def _tiny_link_ae(tmp_path: Path) -> Path:
    from linkkb.reasoners.registry import create

    obs = [Observation((("class", c), ("room", r)), f"o{i}", f"i{i}")
           for i, (c, r) in enumerate([("cup", "kitchen"), ("bowl", "bath")] * 10)]
    data = Dataset.from_observations(SCHEMA, obs, name="tiny")
    cfg = {"max_steps": 10, "eval_steps": 10, "patience": 1, "threads": 1, "d_model": 8, "n_heads": 2, "d_ff": 8}
    return create("link-ae", SCHEMA, **cfg).fit(data, None, seed=0).save(tmp_path / "m")


@pytest.mark.parametrize("torch_answers", ["0", "1"])
def test_overflowing_or_infinite_weights_are_refused_on_both_answer_paths(tmp_path, monkeypatch, torch_answers):
    from safetensors.numpy import load_file, save_file

    from linkkb.reasoners.loading import load_model

    folder = _tiny_link_ae(tmp_path)
    monkeypatch.setenv("LINKKB_TORCH_ANSWERS", torch_answers)
    weights = folder / "weights.safetensors"
    good = load_file(str(weights))
    save_file({k: v * 1e30 if k.startswith("net.") and v.dtype.kind == "f" else v for k, v in good.items()},
              str(weights))
    kb = KnowledgeBase(SCHEMA)
    kb.observe([{"class": "cup", "room": "kitchen"}])
    with pytest.raises(ModelError, match="gives invalid answers .*NaN or infinite.*train it again"):
        kb.use(folder)                        # refused at load, by the probe queries, on either answer path
    save_file({k: np.full_like(v, np.inf) if k == "net.fcn.weight" else v for k, v in good.items()}, str(weights))
    with pytest.raises(ModelError, match="hold infinite values; the model is broken"):
        load_model(folder, SCHEMA, answer_only=True)


@pytest.mark.filterwarnings("ignore:Using .httpx.")
def test_the_service_refuses_a_model_folder_holding_another_reasoner(kbdir, capsys):
    from fastapi.testclient import TestClient

    from linkkb.app.service import create_app

    assert main(["train", "--kb", str(kbdir), "--reasoner", "cooccur", "--no-progress"]) == 0
    shutil.copytree(kbdir / "models" / "cooccur", kbdir / "models" / "link-ae")
    with KnowledgeBase(path=kbdir) as kb, TestClient(create_app(kb, reasoner="cooccur")) as c:
        r = c.post("/ask", json={"known": {"tool": "saw"}, "target": "place", "reasoner": "link-ae"})
        assert r.status_code == 422 and "holds a 'cooccur' model, not 'link-ae'" in r.json()["error"], r.text
        r = c.post("/reload", json={"reasoner": "link-ae"})
        assert r.status_code == 422 and "holds a 'cooccur' model" in r.json()["error"], r.text
        r = c.post("/ask", json={"known": {"tool": "saw"}, "target": "place", "reasoner": "cooccur"})
        assert r.status_code == 200 and r.json()["values"][0] == "pegboard"
