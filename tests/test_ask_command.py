"""``linkkb ask "<command>"``: commands in words answered with ranked (room, location) pairs."""

from __future__ import annotations

import json

from linkkb.app.cli import main


def test_ask_a_command_gives_ranked_room_location_pairs(capsys):
    assert main(["ask", "find a clean glass cup", "--reasoner", "bayes", "--top", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["parse"]["known"] == {"class": ["cup"], "cleanliness": ["clean"], "material": ["glass"]}
    assert out["mode"] == "joint" and len(out["hits"]) == 3
    probs = [h[2] for h in out["hits"]]
    assert probs == sorted(probs, reverse=True) and all(len(h) == 3 for h in out["hits"])


def test_ask_a_command_prints_a_table(capsys):
    assert main(["ask", "find a clean glass cup", "--reasoner", "cooccur", "--top", "2"]) == 0
    out = capsys.readouterr().out
    assert "room" in out and "location" in out and "(cooccur, product)" in out


def test_unknown_word_is_named_and_nothing_is_answered(capsys):
    assert main(["ask", "find the zorblax cup", "--reasoner", "bayes"]) == 2
    captured = capsys.readouterr()
    assert "zorblax" in captured.err and "not understood" in captured.err and captured.out == ""


def test_partial_answers_and_warns(capsys):
    assert main(["ask", "find the zorblax cup", "--reasoner", "bayes", "--partial", "--top", "1"]) == 0
    captured = capsys.readouterr()
    assert "zorblax" in captured.err and "location" in captured.out


def test_a_question_reports_the_asked_value(capsys):
    assert main(["ask", "is the blue bottle full?", "--reasoner", "bayes"]) == 0
    assert "P(fullness = full)" in capsys.readouterr().out


def test_pairs_without_target_are_refused(capsys):
    assert main(["ask", "class=cup", "--reasoner", "bayes"]) == 2
    assert "--target" in capsys.readouterr().err
