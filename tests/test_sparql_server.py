"""A real SPARQL server: ``oxigraph serve`` loaded with a KB export answers like the embedded KB."""

from __future__ import annotations

import json
import subprocess
import time
import urllib.error
import urllib.parse
import urllib.request

import pytest

from linkkb.ontology import namespaces as ns
from servers import free_port, oxigraph_binary

QUERY = f"""SELECT ?room (COUNT(DISTINCT ?obj) AS ?n) WHERE {{
  GRAPH <{ns.OBSERVED_GRAPH}> {{ ?s <{ns.role_iri('dampness')}> ?d ; <{ns.role_iri('room')}> ?room ;
                                 <{ns.OF_OBJECT}> ?obj }}
  FILTER(?d IN (<{ns.value_iri('dampness', 'wet')}>, <{ns.value_iri('dampness', 'damp')}>))
}} GROUP BY ?room ORDER BY ?room"""



def http(url: str, data: bytes | None = None, headers: dict | None = None, method: str | None = None) -> bytes:
    req = urllib.request.Request(url, data=data, headers=headers or {}, method=method)
    with urllib.request.urlopen(req, timeout=30) as r:
        return r.read()


@pytest.fixture
def server(tmp_path):
    binary = oxigraph_binary()
    port = free_port()
    proc = subprocess.Popen([binary, "serve", "--location", str(tmp_path / "db"), "--bind", f"127.0.0.1:{port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    base = f"http://127.0.0.1:{port}"
    try:
        for _ in range(100):
            try:
                http(base + "/query?query=" + urllib.parse.quote("ASK {}"))
                break
            except (urllib.error.URLError, ConnectionError):
                if proc.poll() is not None:
                    pytest.fail(f"oxigraph serve exited: {proc.stderr.read().decode()}")
                time.sleep(0.1)
        yield base
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def test_server_answers_like_the_embedded_kb(kb, server, tmp_path):
    about = kb.observations()[0].iri
    kb.ask({"class": "cup"}, target="room", reasoner="prior", write=True, about=about)
    path = kb.export(tmp_path / "kb.nq")
    http(server + "/store", data=path.read_bytes(), headers={"Content-Type": "application/n-quads"}, method="POST")

    body = http(server + "/query", data=urllib.parse.urlencode({"query": QUERY}).encode(),
                headers={"Content-Type": "application/x-www-form-urlencoded",
                         "Accept": "application/sparql-results+json"})
    remote = [(b["room"]["value"], int(b["n"]["value"])) for b in json.loads(body)["results"]["bindings"]]
    local = [(r["room"], r["n"]) for r in kb.sparql(QUERY)]
    assert remote == local and len(local) >= 2

    count = f"SELECT (COUNT(*) AS ?n) WHERE {{ GRAPH <{ns.PREDICTED_GRAPH}> {{ ?p a <{ns.PREDICTION}> }} }}"
    body = http(server + "/query?query=" + urllib.parse.quote(count), headers={"Accept": "application/sparql-results+json"})
    assert int(json.loads(body)["results"]["bindings"][0]["n"]["value"]) == kb.stats().predictions > 0
