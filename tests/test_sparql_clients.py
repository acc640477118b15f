"""Real SPARQL clients against a real ``linkkb serve`` and, in the same run, a real ``oxigraph serve``
holding the same data: SPARQLWrapper (SELECT and ASK in JSON, XML, CSV, TSV; CONSTRUCT as a Graph;
UPDATE), rdflib's ``SPARQLStore`` and ``SPARQLUpdateStore``, and curl. Every check passes on both, so
linkkb answers as the reference does."""

from __future__ import annotations

import pytest
import SPARQLWrapper  # noqa: F401 - a test dependency: imported, never skipped

from servers import oxigraph_binary
from sparql_clients import CHECKS, run_matrix, served_pair

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")    # rdflib warns about its own internals


@pytest.fixture(scope="module")
def matrix(tmp_path_factory):
    oxigraph_binary()                   # fails the run when the server binary is missing
    out = {}
    for name, serve in served_pair(tmp_path_factory.mktemp("clients")).items():
        with serve() as endpoint:
            out[name] = run_matrix(endpoint)
    return out


@pytest.mark.parametrize("server", ["linkkb serve", "oxigraph serve"])
def test_every_client_check_passes(matrix, server):
    failed = {name: why for name, why in matrix[server].items() if why not in ("ok", "skipped: no curl")}
    assert failed == {}


def test_the_matrix_covers_each_client_and_format(matrix):
    assert {name.split()[0] for name in CHECKS} == {"SPARQLWrapper", "rdflib", "curl"}
    assert set(matrix["linkkb serve"]) == set(matrix["oxigraph serve"]) == set(CHECKS)
