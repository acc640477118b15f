"""The W3C SPARQL 1.1 Graph Store HTTP Protocol tests (``tests/data/w3c-graph-store/``) replayed over
HTTP against a real ``/store``: ``linkkb serve`` or ``oxigraph serve``.

Each test of the two manifests (direct and indirect graph identification) is a list of requests
(method, path, headers, body) with the statuses it may answer and, for a GET, the graph it must
answer (in the media type it names). The path's ``/gsp`` becomes the server's ``/store``; a
``Location`` a test asks for (``mf:expectedLocation``) replaces its template in later requests. A
graph answer passes when its media type is the expected one and the graph it holds is isomorphic
to the expected graph (``rdflib.compare``: blank nodes matched by structure). The tests run in
manifest order on one server, each on an empty store.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from http import HTTPStatus
from pathlib import Path

import httpx

SUITE = Path(__file__).parent / "data" / "w3c-graph-store"
MANIFESTS = ("manifest-direct.ttl", "manifest-indirect.ttl")
MF = "http://www.w3.org/2001/sw/DataAccess/tests/test-manifest#"
HT = "http://www.w3.org/2011/http#"
CNT = "http://www.w3.org/2011/content#"


@dataclass
class Step:
    method: str
    path: str
    headers: dict[str, str]
    body: bytes | None
    statuses: set[int]
    location: str | None = None               # the template the answer's Location fills
    media: str | None = None                  # the graph answer's media type
    graph: bytes | None = None                # the graph answer


@dataclass
class Case:
    name: str
    label: str
    requires: str
    steps: list[Step] = field(default_factory=list)


def _status(iri: str) -> int:
    """``hts:NoContent`` -> 204."""
    name = re.sub(r"(?<=[a-z])(?=[A-Z])", "_", iri.rsplit("#", 1)[-1]).upper()
    return int(HTTPStatus[name])


def _headers(g, node, H) -> dict[str, str]:
    from rdflib.collection import Collection

    head = g.value(node, H.headers)
    return {} if head is None else {str(g.value(h, H.fieldName)).lower(): str(g.value(h, H.fieldValue))
                                    for h in Collection(g, head)}


def _body(g, node, H, C) -> bytes | None:
    body = g.value(node, H.body)
    return None if body is None else str(g.value(body, C.chars)).encode(str(g.value(body, C.characterEncoding) or "UTF-8"))


def load_suite() -> list[Case]:
    """Every test of both manifests, in their order."""
    import rdflib
    from rdflib.collection import Collection

    M, H, C = rdflib.Namespace(MF), rdflib.Namespace(HT), rdflib.Namespace(CNT)
    cases = []
    for name in MANIFESTS:
        path = SUITE / name
        g = rdflib.Graph().parse(path, format="turtle", publicID=path.as_uri())
        manifest = next(g.subjects(rdflib.RDF.type, M.Manifest))
        for test in Collection(g, g.value(manifest, M.entries)):
            action = g.value(test, M.action)
            requires = g.value(test, M.requires)          # put_get_default requires nothing beyond the core
            case = Case(str(test).rsplit("#", 1)[-1], str(g.value(test, M.name)),
                        "Core" if requires is None else str(requires).rsplit("#", 1)[-1])
            for req in Collection(g, g.value(action, H.requests)):
                resp = g.value(req, H.resp)
                location = g.value(resp, M.expectedLocation)
                expected = _headers(g, resp, H).get("content-type")
                case.steps.append(Step(str(g.value(req, H.methodName)), str(g.value(req, H.absolutePath)),
                                       _headers(g, req, H), _body(g, req, H, C),
                                       {_status(str(s)) for s in g.objects(resp, M.expectedStatus)},
                                       None if location is None else str(location),
                                       expected.split(";")[0].strip() if expected else None, _body(g, resp, H, C)))
            cases.append(case)
    return cases


def _graph(data: bytes, media: str, base: str):
    import rdflib

    return rdflib.Graph().parse(data=data, format={"text/turtle": "turtle", "application/n-triples": "nt",
                                                   "application/rdf+xml": "xml"}.get(media, media), publicID=base)


def _check(step: Step, r: httpx.Response, base: str) -> str:
    """'' when the answer is what the step expects, else why not."""
    from rdflib.compare import isomorphic

    if r.status_code not in step.statuses:
        return f"HTTP {r.status_code} (expected {'/'.join(map(str, sorted(step.statuses)))}): {r.text[:200]}"
    if step.location is not None and not r.headers.get("location"):
        return "no Location header"
    if step.graph is None or r.status_code != 200:
        return ""
    media = r.headers.get("content-type", "").split(";")[0].strip()
    if media != step.media:
        return f"content type {media!r}, expected {step.media!r}"
    try:
        if not isomorphic(_graph(r.content, media, base), _graph(step.graph, step.media, base)):
            return f"the graph answered is not the expected one: {r.text[:300]}"
    except Exception as e:  # noqa: BLE001 - an unreadable answer fails the test, with rdflib's reason
        return f"unreadable {media} answer: {e}"
    return ""


def run_case(case: Case, store_url: str, headers: dict[str, str], client: httpx.Client) -> dict:
    """One test on the Graph Store at ``store_url``: {"name", "requires", "passed", "why"}."""
    values: dict[str, str] = {}
    for i, step in enumerate(case.steps):
        path, body = step.path, step.body
        for key, value in values.items():
            path = path.replace(key, value)
            body = body.replace(key.encode(), value.encode()) if body is not None else None
        url = store_url + path[len("/gsp"):]
        try:
            r = client.request(step.method, url, content=body, headers={**headers, **step.headers})
        except httpx.HTTPError as e:                # a malformed answer fails the test, never the run
            return {"name": case.name, "requires": case.requires, "passed": False,
                    "why": f"request {i + 1}: {type(e).__name__}: {e}"}
        why = _check(step, r, url)
        if why:
            return {"name": case.name, "requires": case.requires, "passed": False, "why": f"request {i + 1}: {why}"}
        if step.location is not None:
            values[step.location] = r.headers["location"]
    return {"name": case.name, "requires": case.requires, "passed": True, "why": ""}


def run_suite(store_url: str, headers: dict[str, str], update_url: str, cases: list[Case] | None = None) -> list[dict]:
    """Every test, in manifest order, on one Graph Store, each on an empty store (``DROP ALL`` sent
    to ``update_url`` first: tests reuse graph IRIs and expect 201 for a graph they create) and a
    connection of its own, as the suite's ``ht:Connection`` says."""
    out = []
    for case in load_suite() if cases is None else cases:
        with httpx.Client(timeout=30) as client:
            client.post(update_url, content=b"DROP ALL", headers={**headers, "Content-Type": "application/sparql-update"}
                        ).raise_for_status()
            out.append(run_case(case, store_url, headers, client))
    return out


def summary(results: list[dict]) -> dict:
    """passed / total, by the feature each test requires and in all."""
    out = {}
    for kind in sorted({r["requires"] for r in results}):
        rows = [r for r in results if r["requires"] == kind]
        out[kind] = {"passed": sum(r["passed"] for r in rows), "total": len(rows)}
    out["all"] = {"passed": sum(r["passed"] for r in results), "total": len(results)}
    return out
