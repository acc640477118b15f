"""The W3C SPARQL 1.1 Graph Store HTTP Protocol tests against a real ``linkkb serve`` (token,
``--allow-updates``) at ``/store``, and in the same run a real ``oxigraph serve``: every test passes on
linkkb; Oxigraph's known failures are its two multipart/form-data POSTs (415)."""

from __future__ import annotations

from dataclasses import replace

import httpx
import pytest

from servers import oxigraph_binary
from w3c_graph_store import load_suite, run_case, run_suite, summary
from w3c_protocol import linkkb_endpoint, oxigraph_endpoint

CASES = load_suite()


def _store(endpoint) -> str:
    return endpoint.query_url.rsplit("/", 1)[0] + "/store"


@pytest.fixture(scope="module")
def linkkb(tmp_path_factory):
    with linkkb_endpoint(tmp_path_factory.mktemp("w3c-gsp") / "kb", drop_all=True) as endpoint:
        yield endpoint


def test_the_suite_is_the_w3c_one():
    assert len(CASES) == 13
    assert {c.requires for c in CASES} == {"DirectGraphIdentification", "IndirectGraphIdentification",
                                           "POSTGraphCreation", "Core"}
    assert sum(len(c.steps) for c in CASES) == 39


def test_linkkb_serve_passes_every_graph_store_test(linkkb):
    results = run_suite(_store(linkkb), linkkb.headers, linkkb.update_url, CASES)
    assert [(r["name"], r["why"]) for r in results if not r["passed"]] == []
    assert summary(results)["all"] == {"passed": 13, "total": 13}


def test_a_wrong_answer_fails_its_test(linkkb):
    """The checks can fail: the expected graph of a GET changed by one literal, or an expected status
    the server does not give, fail the test."""
    case = next(c for c in CASES if c.name == "put_get_repeat_indirect")
    steps = list(case.steps)
    steps[1] = replace(steps[1], graph=steps[1].graph.replace(b"John Doe", b"John Roe"))
    wrong_graph = replace(case, steps=steps)
    wrong_status = replace(case, steps=[replace(case.steps[0], statuses={200})] + case.steps[1:])
    for wrong in (wrong_graph, wrong_status):
        httpx.post(linkkb.update_url, content=b"DROP ALL",
                   headers={**linkkb.headers, "Content-Type": "application/sparql-update"}).raise_for_status()
        with httpx.Client(timeout=30) as client:
            result = run_case(wrong, _store(linkkb), linkkb.headers, client)
        assert not result["passed"], wrong


def test_oxigraph_serve_beside_it(tmp_path):
    oxigraph_binary()                   # fails the run when the server binary is missing
    with oxigraph_endpoint(tmp_path / "ox") as endpoint:
        results = run_suite(_store(endpoint), endpoint.headers, endpoint.update_url, CASES)
    assert {r["name"] for r in results if not r["passed"]} <= {"post_get_post_get_direct",
                                                               "post_get_post_get_indirect"}   # multipart: 415
    assert summary(results)["all"]["passed"] >= 11
