"""Real SPARQL clients (SPARQLWrapper, rdflib's ``SPARQLStore`` / ``SPARQLUpdateStore``, curl) against
an endpoint, as a matrix of named checks: what each client gets back, in the type it promises, with
the terms kept, and whether its updates are made.

Both servers hold the same data (:func:`terms_update`): one node with a language-tagged string, an
xsd:decimal, an xsd:date, an xsd:dateTime and an IRI, in the named graph :data:`GRAPH`.
"""

from __future__ import annotations

import shutil
import subprocess
import warnings
from typing import Callable

GRAPH = "urn:linkkb:test:terms"
NODE = "urn:linkkb:test:node"
EX = "http://example.org/"
SELECT = (f"SELECT ?label ?price ?day ?at ?link WHERE {{ GRAPH <{GRAPH}> {{ <{NODE}> <{EX}label> ?label ; "
          f"<{EX}price> ?price ; <{EX}day> ?day ; <{EX}at> ?at ; <{EX}link> ?link }} }}")
ASK = f"ASK {{ GRAPH <{GRAPH}> {{ <{NODE}> <{EX}label> \"chat\"@fr }} }}"
CONSTRUCT = f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{GRAPH}> {{ ?s ?p ?o }} }}"
XSD = "http://www.w3.org/2001/XMLSchema#"


def terms_update() -> str:
    """The update that writes the test data."""
    return (f'INSERT DATA {{ GRAPH <{GRAPH}> {{ <{NODE}> <{EX}label> "chat"@fr ; '
            f'<{EX}price> "1.50"^^<{XSD}decimal> ; <{EX}day> "2020-01-01"^^<{XSD}date> ; '
            f'<{EX}at> "2020-01-01T10:00:00Z"^^<{XSD}dateTime> ; <{EX}link> <{EX}thing> }} }}')


def _wrapper(ep, fmt: str, query: str):
    from SPARQLWrapper import SPARQLWrapper

    client = SPARQLWrapper(ep.query_url)
    for k, v in ep.headers.items():
        client.addCustomHttpHeader(k, v)
    client.setQuery(query)
    client.setReturnFormat(fmt)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)     # SPARQLWrapper warns when it got another format
        return client.query().convert()


def _json_terms(data: dict) -> bool:
    row = data["results"]["bindings"][0]
    return (row["label"].get("xml:lang") == "fr" and row["price"].get("datatype") == XSD + "decimal"
            and row["day"].get("datatype") == XSD + "date" and row["at"].get("datatype") == XSD + "dateTime"
            and row["link"]["type"] == "uri")


def _graph_terms(graph) -> bool:
    import rdflib

    objects = {str(p): o for _, p, o in graph}
    label, price = objects.get(EX + "label"), objects.get(EX + "price")
    return (isinstance(label, rdflib.Literal) and label.language == "fr" and price is not None
            and str(price.datatype) == XSD + "decimal" and len(graph) == 5)


def sw_select_json(ep) -> bool:
    return _json_terms(_wrapper(ep, "json", SELECT))


def sw_select_xml(ep) -> bool:
    doc = _wrapper(ep, "xml", SELECT)
    return 'xml:lang="fr"' in doc.toxml() and f'datatype="{XSD}decimal"' in doc.toxml()


def sw_select_csv(ep) -> bool:
    text = _wrapper(ep, "csv", SELECT).decode()
    return text.splitlines()[0].strip() == "label,price,day,at,link" and "chat" in text


def sw_select_tsv(ep) -> bool:
    text = _wrapper(ep, "tsv", SELECT).decode()
    return text.splitlines()[0].strip() == "?label\t?price\t?day\t?at\t?link" and '"chat"@fr' in text


def sw_ask_json(ep) -> bool:
    return _wrapper(ep, "json", ASK)["boolean"] is True


def sw_ask_xml(ep) -> bool:
    return "<boolean>true</boolean>" in _wrapper(ep, "xml", ASK).toxml()


def sw_ask_csv(ep) -> bool:
    return _wrapper(ep, "csv", ASK).decode().strip().lower().endswith("true")


def sw_ask_tsv(ep) -> bool:
    return _wrapper(ep, "tsv", ASK).decode().strip().lower().endswith("true")


def sw_construct_graph(ep) -> bool:
    return _graph_terms(_wrapper(ep, "xml", CONSTRUCT))           # RDF/XML, converted to an rdflib Graph


def sw_construct_jsonld(ep) -> bool:
    return _graph_terms(_wrapper(ep, "json-ld", CONSTRUCT))


def sw_construct_turtle(ep) -> bool:
    import rdflib

    return _graph_terms(rdflib.Graph().parse(data=_wrapper(ep, "turtle", CONSTRUCT), format="turtle"))


def _sparqlstore(ep, fmt: str):
    import rdflib
    from rdflib.plugins.stores.sparqlstore import SPARQLStore

    return rdflib.Graph(SPARQLStore(query_endpoint=ep.query_url, returnFormat=fmt, headers=dict(ep.headers)))


def _rows_terms(rows) -> bool:
    import rdflib

    row = list(rows)[0]
    return (row[0].language == "fr" and str(row[1].datatype) == XSD + "decimal"
            and str(row[3].datatype) == XSD + "dateTime" and isinstance(row[4], rdflib.URIRef))


def rdflib_select_xml(ep) -> bool:
    return _rows_terms(_sparqlstore(ep, "xml").query(SELECT))


def rdflib_select_json(ep) -> bool:
    return _rows_terms(_sparqlstore(ep, "json").query(SELECT))


def rdflib_ask(ep) -> bool:
    return _sparqlstore(ep, "xml").query(ASK).askAnswer is True


def rdflib_construct(ep) -> bool:
    return _graph_terms(_sparqlstore(ep, "xml").query(CONSTRUCT).graph)


def _curl(ep, accept: str, query: str) -> tuple[int, str, bytes]:
    auth = [a for k, v in ep.headers.items() for a in ("-H", f"{k}: {v}")]
    out = subprocess.run(["curl", "-s", "-o", "-", "-w", "\n%{http_code} %{content_type}", "-H", f"Accept: {accept}",
                          *auth, "--data-urlencode", f"query={query}", ep.query_url], capture_output=True, timeout=30)
    body, _, tail = out.stdout.rpartition(b"\n")
    code, _, ctype = tail.decode().partition(" ")
    return int(code or 0), ctype, body


def curl_select_each_format(ep) -> bool:
    wanted = {"application/sparql-results+json": b'"xml:lang":"fr"', "application/sparql-results+xml": b'xml:lang="fr"',
              "text/csv": b"chat", "text/tab-separated-values": b'"chat"@fr'}
    return all(code == 200 and ctype.startswith(accept) and marker in body
               for accept, marker in wanted.items() for code, ctype, body in [_curl(ep, accept, SELECT)])


def curl_construct_each_format(ep) -> bool:
    types = ("text/turtle", "application/n-triples", "application/n-quads", "application/trig",
             "application/rdf+xml", "application/ld+json")
    return all(code == 200 and ctype.startswith(t) for t in types for code, ctype, _ in [_curl(ep, t, CONSTRUCT)])


def curl_unacceptable_is_406(ep) -> bool:
    return _curl(ep, "image/png", SELECT)[0] == 406


def sw_update(ep) -> bool:
    from SPARQLWrapper import POST, SPARQLWrapper

    client = SPARQLWrapper(ep.query_url, updateEndpoint=ep.update_url)
    for k, v in ep.headers.items():
        client.addCustomHttpHeader(k, v)
    client.setMethod(POST)
    client.setQuery('INSERT DATA { GRAPH <urn:linkkb:test:sw> { <urn:a> <urn:b> "sw"@en } }')
    code = client.query().response.status
    return 200 <= code < 300 and _wrapper(ep, "json", 'ASK { GRAPH <urn:linkkb:test:sw> { <urn:a> <urn:b> "sw"@en } }')[
        "boolean"] is True


def rdflib_update(ep) -> bool:
    import rdflib
    from rdflib.plugins.stores.sparqlstore import SPARQLUpdateStore

    store = SPARQLUpdateStore(query_endpoint=ep.query_url, update_endpoint=ep.update_url, headers=dict(ep.headers))
    store.update('INSERT DATA { GRAPH <urn:linkkb:test:rdflib> { <urn:a> <urn:b> "rdflib"@en } }')
    graph = rdflib.Graph(store)
    return graph.query('ASK { GRAPH <urn:linkkb:test:rdflib> { <urn:a> <urn:b> "rdflib"@en } }').askAnswer is True


CHECKS: dict[str, Callable[..., bool]] = {
    "SPARQLWrapper SELECT json": sw_select_json, "SPARQLWrapper SELECT xml": sw_select_xml,
    "SPARQLWrapper SELECT csv": sw_select_csv, "SPARQLWrapper SELECT tsv": sw_select_tsv,
    "SPARQLWrapper ASK json": sw_ask_json, "SPARQLWrapper ASK xml": sw_ask_xml,
    "SPARQLWrapper ASK csv": sw_ask_csv, "SPARQLWrapper ASK tsv": sw_ask_tsv,
    "SPARQLWrapper CONSTRUCT as Graph (rdf/xml)": sw_construct_graph,
    "SPARQLWrapper CONSTRUCT as Graph (json-ld)": sw_construct_jsonld,
    "SPARQLWrapper CONSTRUCT turtle": sw_construct_turtle,
    "rdflib SPARQLStore SELECT xml": rdflib_select_xml, "rdflib SPARQLStore SELECT json": rdflib_select_json,
    "rdflib SPARQLStore ASK": rdflib_ask, "rdflib SPARQLStore CONSTRUCT": rdflib_construct,
    "SPARQLWrapper UPDATE (POST)": sw_update, "rdflib SPARQLUpdateStore UPDATE": rdflib_update,
    "curl SELECT json/xml/csv/tsv": curl_select_each_format,
    "curl CONSTRUCT ttl/nt/nq/trig/rdfxml/jsonld": curl_construct_each_format,
    "curl unacceptable Accept -> 406": curl_unacceptable_is_406,
}


def run_matrix(ep) -> dict[str, str]:
    """Each check on an endpoint (``w3c_protocol.Endpoint``): "ok", or what went wrong."""
    out = {}
    for name, check in CHECKS.items():
        if name.startswith("curl") and shutil.which("curl") is None:
            out[name] = "skipped: no curl"
            continue
        try:
            out[name] = "ok" if check(ep) else "wrong answer"
        except Exception as e:  # noqa: BLE001 - the matrix records what each client does
            out[name] = f"{type(e).__name__}: {str(e)[:200]}"
    return out


def served_pair(tmp):
    """Context managers for ``linkkb serve`` (token, --allow-updates) and ``oxigraph serve`` holding
    the test data; each yields its ``w3c_protocol.Endpoint``."""
    import contextlib

    import httpx

    from w3c_protocol import linkkb_endpoint, oxigraph_endpoint

    @contextlib.contextmanager
    def linkkb():
        from linkkb import KnowledgeBase

        with KnowledgeBase("link", path=tmp / "kb") as kb:
            kb.update(terms_update())
        with linkkb_endpoint(tmp / "kb", drop_all=True) as endpoint:
            yield endpoint

    @contextlib.contextmanager
    def oxigraph():
        with oxigraph_endpoint(tmp / "oxigraph") as endpoint:
            httpx.post(endpoint.update_url, data={"update": terms_update()}, timeout=30).raise_for_status()
            yield endpoint

    return {"linkkb serve": linkkb, "oxigraph serve": oxigraph}
