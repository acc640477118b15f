"""One default reasoner on every surface: the KB's most recently trained model (trained in this
process or stored in the KB folder), else cooccur; a plain training trains auto. Python, the CLI and
a real ``linkkb serve`` answer with the same one."""

from __future__ import annotations

import json

import httpx
import pytest

from linkkb import KnowledgeBase
from conftest import make_observations, serve_kb
from servers import AUTH, TOKEN, serve_folder

QUERY = {"class": "cup", "material": "glass"}


def test_in_memory_kb_answers_with_cooccur_until_a_model_is_trained():
    kb = KnowledgeBase("link")
    kb.observe(make_observations())
    assert kb.default_reasoner() == "cooccur"
    assert kb.ask(QUERY, target="location").reasoner == "cooccur"
    kb.train("prior")
    assert kb.default_reasoner() == "prior"
    assert kb.ask(QUERY, target="location").reasoner == "prior"
    assert kb.ask(QUERY, target=["room", "location"]).reasoner == "prior"          # a joint ask
    assert [d.reasoner for d in kb.ask_many([(QUERY, "room")])] == ["prior"]
    assert kb.search(QUERY).reasoner == "prior"
    kb.train("cooccur")                                                           # the most recent wins
    assert kb.ask(QUERY, target="location").reasoner == "cooccur"
    kb.train("prior")
    assert kb.ask({}, "location", object="1").reasoner == "persistence+prior"   # object memory rests on it


def test_infer_writes_the_default_reasoners_predictions():
    kb = KnowledgeBase("link")
    kb.observe(make_observations())
    kb.train("prior")
    kb.observe(QUERY, object_id="cup-9")                     # seen; its room is unknown
    report = kb.infer(roles="room")
    assert report.reasoner == "prior" and report.written > 0
    assert all(":prior-" in p["run"] for p in kb.predictions())


def test_the_folders_most_recent_model_wins_across_processes(tmp_path):
    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as a:
        a.observe(make_observations())
        a.train("cooccur")
    with KnowledgeBase("link", path=folder, read_only=True) as b:             # another process: what is stored
        assert b.default_reasoner() == "cooccur"
    with KnowledgeBase("link", path=folder) as c:
        c.train("prior")
        assert c.default_reasoner() == "prior"
    with KnowledgeBase("link", path=folder) as d:
        assert d.default_reasoner() == "prior"
        d.train("cooccur", save=False)                                        # newer, kept in this process only
        assert d.default_reasoner() == "cooccur"
    with KnowledgeBase("link", path=folder, read_only=True) as e:
        assert e.default_reasoner() == "prior"


def test_use_chooses_the_default_and_a_named_object_ask_does_not(tmp_path):
    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe(make_observations())
        kb.train("prior")
        kb.train("cooccur")
    with KnowledgeBase("link", path=folder) as kb:
        assert kb.default_reasoner() == "cooccur"
        kb.ask({}, "location", object="1", reasoner="prior")          # loads prior for object memory
        assert kb.default_reasoner() == "cooccur"
        kb.use(folder / "models" / "prior")                            # the user's choice
        assert kb.default_reasoner() == "prior"
        assert kb.ask(QUERY, target="location").reasoner == "prior"


def test_a_plain_train_trains_auto():
    kb = KnowledgeBase("link")
    kb.observe(make_observations() * 3)
    model = kb.train(candidates="lca", valid=0.4)
    assert model.name == "auto" and kb.default_reasoner() == "auto"


def test_the_cli_asks_and_infers_with_the_most_recent_model(tmp_path, capsys):
    from linkkb.app.cli import main

    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe(make_observations())
    kb_arg = ["--kb", str(folder)]
    assert main(["ask", "class=cup", "--target", "room", *kb_arg, "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["reasoner"] == "cooccur"
    assert "no trained model" in out.err and "training cooccur" in out.err
    assert main(["train", *kb_arg, "--reasoner", "prior", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["ask", "class=cup", "--target", "room", *kb_arg, "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["reasoner"] == "prior" and "training" not in out.err
    assert main(["infer", *kb_arg, "--roles", "room"]) == 0
    out = capsys.readouterr()
    assert out.out.startswith("prior (") and "training" not in out.err


@pytest.fixture()
def served(tmp_path):
    with serve_kb(tmp_path / "kb", "--token", TOKEN) as (base, _), \
            httpx.Client(base_url=base, headers=AUTH, timeout=60) as client:          # no --reasoner
        yield client


def test_the_server_answers_with_the_most_recent_model(served):
    client = served
    assert client.get("/health").json()["reasoner"] == "cooccur"
    ask = {"known": QUERY, "target": "location"}
    assert client.post("/ask", json=ask).json()["reasoner"] == "cooccur"
    r = client.post("/train", json={"reasoner": "prior"})
    assert r.status_code == 200, r.text
    assert client.get("/health").json()["reasoner"] == "prior"
    assert client.post("/ask", json=ask).json()["reasoner"] == "prior"
    joint = client.post("/ask", json={"known": QUERY, "target": ["room", "location"]})
    assert joint.status_code == 200 and joint.json()["reasoner"] == "prior"
    assert client.post("/search", json={"known": QUERY}).json()["reasoner"] == "prior"
    assert client.post("/ask", json={**ask, "reasoner": "cooccur"}).json()["reasoner"] == "cooccur"


def test_a_servers_own_reasoner_stays_its_default(tmp_path):
    folder = tmp_path / "kb"
    with KnowledgeBase("link", path=folder) as kb:
        kb.observe(make_observations())
        kb.train("prior")
    with serve_folder(folder, "--token", TOKEN, "--reasoner", "cooccur") as (base, _), \
            httpx.Client(base_url=base, headers=AUTH, timeout=60) as client:
        assert client.get("/health").json()["reasoner"] == "cooccur"
        got = client.post("/ask", json={"known": QUERY, "target": "location"}).json()
        assert got["reasoner"] == "cooccur"
