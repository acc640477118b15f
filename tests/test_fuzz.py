"""Property-based fuzzing (Hypothesis): random bytes, random JSON values and random pair strings
thrown at the JSONL reader, the pair parser and the CLI. Every input ends in a result or in one
clean linkkb error, never another exception, and a failed command leaves the KB unchanged."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from linkkb.app.cli import main
from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import DataFormatError, LinkKBError, Observation, Query, QueryError, parse_pairs, read_jsonl
from linkkb.ontology.jsonl import parse_line

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
SLOW = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=5), kids, max_size=3),
    max_leaves=8)
names = st.sampled_from(["class", "material", "room", "cup", "glass", "kitchen", "", " ", "x"]) | st.text(max_size=6)
pairs = st.lists(st.one_of(st.tuples(names, names).map(list), json_values), max_size=4)
lines = st.fixed_dictionaries({}, optional={"object_id": json_values, "instance_id": json_values,
                                            "properties": st.one_of(pairs, json_values),
                                            "time": json_values, "source": json_values, "iri": json_values})


def _is_clean(o: Observation) -> bool:
    return (all(isinstance(r, str) and isinstance(v, str) and r.strip() and v.strip() for r, v in o.pairs)
            and all(x is None or isinstance(x, str) for x in (o.object_id, o.instance_id, o.time, o.source)))


@FUZZ
@given(data=st.binary(max_size=200))
def test_jsonl_reader_on_random_bytes(tmp_path, data):
    path = tmp_path / "x.jsonl"
    path.write_bytes(data)
    try:
        out = read_jsonl(path)
    except DataFormatError as e:
        assert str(e).startswith(f"{path}:")
    else:
        assert all(_is_clean(o) for o in out)


@FUZZ
@given(value=st.one_of(lines, json_values))
def test_jsonl_line_on_random_json_values(value):
    text = json.dumps(value)
    try:
        o = parse_line(text)
    except ValueError as e:               # what read_jsonl turns into "FILE:LINE: malformed observation: ..."
        assert str(e)
    else:
        assert isinstance(value, dict) and _is_clean(o)
        for key in ("object_id", "instance_id"):
            v = value.get(key)
            assert v is None or isinstance(v, (str, int)) and not isinstance(v, bool)
        for _, v in value["properties"]:
            assert isinstance(v, str) or isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@FUZZ
@given(text=st.text(max_size=40) | st.lists(st.sampled_from(["class", "=", "cup", " ", ",", "'", '"', "room", "x"]),
                                             max_size=12).map("".join))
def test_pair_parser_on_random_strings(text):
    try:
        out = parse_pairs(text)
    except QueryError as e:
        assert "role=value" in str(e)
    else:
        assert all(isinstance(r, str) and isinstance(v, str) and r for r, v in out)
    try:
        Query.make(text, "room")
    except QueryError:
        pass


@FUZZ
@given(known=json_values, target=json_values)
def test_query_make_on_random_values(known, target):
    try:
        q = Query.make(known, target)
    except LinkKBError:
        return
    assert all(isinstance(t, str) for t in q.targets)


# ---- the CLI: one KB folder for the module, checked unchanged after every failed command ----------------

@pytest.fixture(scope="module")
def kbdir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fuzz")
    obs = [Observation.make({"class": c, "room": r}, object_id=i) for i, (c, r) in
           enumerate([("cup", "kitchen"), ("bowl", "kitchen"), ("sponge", "bathroom")] * 4)]
    with KnowledgeBase("link", path=d / "kb") as kb:
        kb.observe(obs)
    assert main(["train", "--kb", str(d / "kb"), "--reasoner", "prior", "--no-progress"]) == 0
    return d / "kb"


def _state(folder: Path) -> tuple:
    with KnowledgeBase(path=folder, read_only=True) as kb:
        triples = sorted(kb.store.query("SELECT ?s ?p ?o WHERE { GRAPH ?g { ?s ?p ?o } }").tuples())
        return kb.data_version, len(triples), hash(tuple(triples))


def _one_clean_error(err: str) -> bool:
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning:")]
    return len(lines) == 1 and lines[0].startswith(("error:", "linkkb ")) and "Traceback" not in err


@SLOW
@given(data=st.binary(max_size=300) | st.lists(lines, max_size=3).map(
    lambda ls: "\n".join(json.dumps(x) for x in ls).encode()))
def test_cli_import_of_random_files(kbdir, tmp_path_factory, capsys, data):
    before = _state(kbdir)
    path = tmp_path_factory.mktemp("f") / "random.jsonl"
    path.write_bytes(data)
    code = main(["import", str(path), "--kb", str(kbdir)])
    err = capsys.readouterr().err
    assert code in (0, 2)
    if code == 2:
        assert _one_clean_error(err), err
        assert _state(kbdir) == before


@SLOW
@given(known=st.text(max_size=30), target=st.sampled_from(["room", "rooom", "class", "room,room", "", ",", "material"]))
def test_cli_ask_with_random_pairs(kbdir, capsys, known, target):
    before = _state(kbdir)
    code = main(["ask", "--target", target, "--kb", str(kbdir), "--reasoner", "prior", "--", known])
    cap = capsys.readouterr()
    assert code in (0, 2)
    if code == 2:
        assert _one_clean_error(cap.err), cap.err
    assert _state(kbdir) == before                               # ask never changes the KB
