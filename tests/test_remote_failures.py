"""A remote store cannot take the process down: every misbehaving endpoint (tests/bad_endpoints.py,
a real HTTP server on loopback) ends a command as one ``error:`` line naming the endpoint, exit 2,
no traceback, with memory bounded; a store without a union default graph is detected and its
named graphs sent as the query's dataset; ``sparql --update`` works on a remote store, through the
KB's schema check."""

from __future__ import annotations

import re
import subprocess
import sys
import time

import httpx
import pytest

from linkkb.app.cli import main
from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import write_jsonl
from linkkb.store.base import StoreError
from linkkb.store.remote import SparqlStore

from bad_endpoints import MODES, bad_endpoint
from servers import oxigraph_serve

COMMANDS = {
    "stats": ["stats"],
    "sparql": ["sparql", "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"],
    "ask": ["ask", "class=cup", "--target", "location"],
    "train": ["train", "--no-progress"],
    "export": ["export", "{tmp}/out.nq"],
    "import": ["import", "{tmp}/obs.jsonl"],
}


@pytest.fixture(scope="module")
def bad():
    with bad_endpoint() as url:
        yield url


@pytest.fixture
def home(tmp_path, monkeypatch, observations):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("LINKKB_HOME", raising=False)
    monkeypatch.setenv("LINKKB_SPARQL_TIMEOUT", "2")
    write_jsonl(tmp_path / "obs.jsonl", observations[:20])
    return tmp_path


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("command", COMMANDS)
def test_a_misbehaving_endpoint_is_one_error_line_naming_it(bad, home, capsys, mode, command):
    if (mode, command) == ("no-rows", "sparql"):
        pytest.skip("no row is a valid answer to a user's query: printed as 0 rows")
    endpoint = f"{bad}/{mode}/query"
    argv = [a.replace("{tmp}", str(home)) for a in COMMANDS[command]] + ["--store", "sparql", "--endpoint", endpoint]
    t = time.monotonic()
    code = main(argv)
    seconds = time.monotonic() - t
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("warning:")]
    assert code == 2, (code, err)
    assert len(lines) == 1 and lines[0].startswith("error: the SPARQL store at " + endpoint), err
    assert "Traceback" not in err
    assert seconds < 30                  # a generous bound: every answer is over within its 2 s timeout
    assert not (home / "out.nq").exists()


def test_each_failure_says_what_was_wrong(bad):
    expected = {"endless": "sent more than 1 MiB", "html": "answered with text/html",
                "wrong-variable": "answered with variables the query does not have (?x)", "no-rows": "answered 0 rows",
                "redirect": "redirects in a loop", "bad-xml": "invalid SPARQL XML", "truncated": "does not answer",
                "silent": "did not answer the query within 1 s"}
    for mode, words in expected.items():
        store = SparqlStore(f"{bad}/{mode}/query", timeout=1, max_bytes=1 << 20)
        with pytest.raises(StoreError, match="the SPARQL store at .* " + re.escape(words)):
            store.count()
        store.close()
    store = SparqlStore(f"{bad}/endless-nt/query", timeout=1, max_graph_bytes=8 << 20)
    with pytest.raises(StoreError, match="more than 8 MiB for one graph|did not finish sending a graph in time"):
        list(store.triples("urn:linkkb:observed"))
    store.close()
    store = SparqlStore(f"{bad}/many-rows/query", max_rows=1000)
    assert len(SparqlStore(f"{bad}/many-rows/query").query("SELECT ?n WHERE { ?s ?p ?n }")) == 5000
    with pytest.raises(StoreError, match="more than 1,000 rows"):
        store.query("SELECT ?n WHERE { ?s ?p ?n }")
    store.close()


def test_an_endless_answer_keeps_memory_bounded_and_fails_within_the_timeout(bad, tmp_path):
    """In a fresh process (its peak RSS is its own): ``linkkb stats`` against an endpoint that
    streams an endless result, and one that streams an endless graph to ``export``."""
    env = {"XDG_DATA_HOME": str(tmp_path), "PATH": "/usr/bin:/bin", "LINKKB_SPARQL_TIMEOUT": "10"}
    # The command is started by a small launcher process, which reports its child's peak RSS: a child
    # forked from this (large) test process would count this process's pages as its own.
    launcher = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL); "
                "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    for mode, command in (("endless", ["stats"]), ("endless-nt", ["export", str(tmp_path / "out.nq")])):
        t = time.monotonic()
        proc = subprocess.run([sys.executable, "-c", launcher, sys.executable, "-m", "linkkb", *command, "--store",
                               "sparql", "--endpoint", f"{bad}/{mode}/query"], capture_output=True, text=True, env=env)
        code, maxrss = (int(x) for x in proc.stdout.split())
        err = proc.stderr
        assert code == 2 and err.startswith("error: the SPARQL store at"), err
        assert time.monotonic() - t < 90    # its 10 s timeout, the start of a busy machine (benchmarks/remote_limits.py times it)
        assert maxrss / 1024 < 500, maxrss


def test_a_store_without_a_union_default_graph_is_detected_and_still_answers(tmp_path, observations):
    with oxigraph_serve(tmp_path / "ox", union_default_graph=False) as base:
        kb = KnowledgeBase("link", store=SparqlStore(base + "/query", gsp=base + "/store"))
        kb.observe(observations)
        with pytest.warns(UserWarning, match="does not make its default graph the union"):
            rows = kb.sparql("SELECT ?s WHERE { ?s a lk:Observation }")
        assert len(rows) == 8
        assert len(kb.sparql("SELECT ?s WHERE { ?s lk:class ?c }")) == 8      # warned once, still answered
        named = kb.sparql("SELECT ?s WHERE { GRAPH <urn:linkkb:observed> { ?s a lk:Observation } }")
        assert len(named) == 8
        kb.close()
    with oxigraph_serve(tmp_path / "ox2") as base:            # a union default graph: nothing to say
        store = SparqlStore(base + "/query")
        kb = KnowledgeBase("link", store=store)
        kb.observe(observations[:5])
        assert store.union_default_graph() is True and store.default_dataset() is None
        kb.close()


def _count(base: str, pattern: str) -> int:
    r = httpx.post(base + "/query", data={"query": f"SELECT (COUNT(*) AS ?n) WHERE {{ {pattern} }}"},
                   headers={"Accept": "application/sparql-results+json"}, timeout=30)
    return int(r.json()["results"]["bindings"][0]["n"]["value"])


def test_sparql_update_on_a_remote_store_goes_through_the_schema_check(home, capsys):
    lk = "https://w3id.org/linkkb/ontology#"
    with oxigraph_serve(home / "ox") as base:
        remote = ["--store", "sparql", "--endpoint", base + "/query", "--gsp-endpoint", base + "/store"]
        assert main(["import", str(home / "obs.jsonl"), *remote]) == 0
        before = _count(base, "GRAPH ?g { ?s ?p ?o }")
        obs = httpx.post(base + "/query", data={"query": f"SELECT ?s WHERE {{ GRAPH ?g {{ ?s <{lk}class> ?c }} }} LIMIT 1"},
                         headers={"Accept": "application/sparql-results+json"}).json()["results"]["bindings"][0]["s"]["value"]
        second_class = f"INSERT DATA {{ GRAPH <urn:linkkb:observed> {{ <{obs}> lk:class <https://example.org/nope> }} }}"
        capsys.readouterr()
        assert main(["sparql", second_class, "--update", *remote]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: the update was refused, nothing changed") and "not a value of that role" in err
        assert _count(base, "GRAPH ?g { ?s ?p ?o }") == before

        delete = f"DELETE WHERE {{ GRAPH <urn:linkkb:observed> {{ <{obs}> ?p ?o }} }}"
        assert main(["sparql", delete, "--update", *remote]) == 0
        assert "observed facts added or removed" in capsys.readouterr().err
        assert _count(base, f"GRAPH ?g {{ <{obs}> ?p ?o }}") == 0
        assert _count(base, "GRAPH ?g { ?s ?p ?o }") < before
