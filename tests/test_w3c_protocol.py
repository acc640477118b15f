"""The W3C SPARQL 1.1 Protocol test suite against a real ``linkkb serve`` (token, --allow-updates)
and, in the same run, a real ``oxigraph serve``: every test passes on linkkb; Oxigraph's known
failure (``bad_update_get``: a GET to /update answers its service description) stays the only one."""

from __future__ import annotations

import pytest

from servers import oxigraph_binary
from w3c_protocol import (linkkb_endpoint, load_suite, oxigraph_endpoint, run_case,
                         run_suite, strip_params, summary)

CASES = load_suite()


@pytest.fixture(scope="module")
def linkkb(tmp_path_factory):
    with linkkb_endpoint(tmp_path_factory.mktemp("w3c") / "kb", drop_all=True) as endpoint:
        yield endpoint


def test_the_suite_is_the_w3c_one():
    assert len(CASES) == 34
    assert sum(c.kind == "query" for c in CASES) == 20 and sum(c.kind == "update" for c in CASES) == 14
    assert sum(bool(c.control) for c in CASES) == 10         # every dataset test has its control


def test_linkkb_serve_passes_every_protocol_test(linkkb):
    results = run_suite(linkkb, CASES)
    failed = [(r["name"], r["why"]) for r in results if not r["passed"]]
    assert failed == []
    assert summary(results)["all"] == {"passed": 34, "total": 34}


def test_the_controls_catch_an_endpoint_that_ignores_the_dataset(linkkb):
    """The dataset parameters taken out of every request (what an endpoint ignoring them sees):
    then each dataset test or its control fails."""
    import httpx
    from dataclasses import replace

    def ignoring(steps):
        return [replace(s, query_string=strip_params(s.query_string)) for s in steps]

    with httpx.Client(timeout=30) as client:
        for case in (c for c in CASES if c.control):
            ignored = replace(case, steps=ignoring(case.steps), control=ignoring(case.control))
            assert not run_case(ignored, linkkb, client)["passed"], case.name


def test_oxigraph_serve_beside_it(tmp_path):
    oxigraph_binary()                   # fails the run when the server binary is missing
    with oxigraph_endpoint(tmp_path / "ox") as endpoint:
        results = run_suite(endpoint, CASES)
    assert {r["name"] for r in results if not r["passed"]} <= {"bad_update_get"}   # its GET /update: a description
    assert summary(results)["query"] == {"passed": 20, "total": 20}
