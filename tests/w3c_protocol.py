"""The W3C SPARQL 1.1 Protocol tests (``tests/data/w3c-protocol/manifest.ttl``) replayed over HTTP
against a real endpoint: ``linkkb serve`` or ``oxigraph serve``, both started here on loopback.

Each test of the manifest is a list of HTTP requests (method, path with query string, headers, body)
with the expected status class, answer format and boolean. The path's ``/sparql/`` becomes the
endpoint's query or update URL (one URL for linkkb, ``/query`` and ``/update`` for Oxigraph). Before
every test the endpoint holds the suite's three graphs (``data1.nt``-``data3.nt`` in the named graphs
their labels give) and nothing else.

**Controls.** A dataset test could pass on an endpoint that ignored the dataset parameters (linkkb's
default graph is the union of all graphs). So each dataset test also runs a control: the same
requests with one graph taken out of the protocol dataset (queries), or with no update dataset at
all (updates), whose ASK must then answer false. A dataset test passes only if its control does.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator
from urllib.parse import parse_qsl, urlencode

import httpx

from servers import free_port, oxigraph_binary, stop, wait_for_port

SUITE = Path(__file__).parent / "data" / "w3c-protocol"
MF = "http://www.w3.org/2001/sw/DataAccess/tests/test-manifest#"
HT = "http://www.w3.org/2011/http#"
CNT = "http://www.w3.org/2011/content#"
UT = "http://www.w3.org/2009/sparql/tests/test-update#"
DATASET_PARAMS = ("default-graph-uri", "named-graph-uri")
USING_PARAMS = ("using-graph-uri", "using-named-graph-uri")
TOKEN = "w3c-protocol-token"


@dataclass
class Step:
    method: str
    query_string: str
    headers: dict[str, str]
    body: bytes | None
    statuses: set[str]                    # "2xx", "3xx", "4xx"
    form: str | None = None               # "boolean", "tabular", "RDF"
    boolean: bool | None = None


@dataclass
class Case:
    name: str
    steps: list[Step]
    kind: str = "query"                   # "query" or "update"
    control: list[Step] = field(default_factory=list)


def _items(g, head) -> list:
    from rdflib.collection import Collection

    return list(Collection(g, head))


def load_suite(path: Path = SUITE / "manifest.ttl") -> list[Case]:
    """Every test of the manifest, in its order, with its control where it has one."""
    import rdflib

    g = rdflib.Graph().parse(path, format="turtle", publicID=path.as_uri())
    M, H, C = rdflib.Namespace(MF), rdflib.Namespace(HT), rdflib.Namespace(CNT)
    manifest = next(g.subjects(rdflib.RDF.type, M.Manifest))
    cases = []
    for test in _items(g, g.value(manifest, M.entries)):
        action = g.value(test, M.action)
        steps = []
        for req in _items(g, g.value(action, H.requests)):
            path = str(g.value(req, H.absolutePath))
            headers = {}
            for h in _items(g, g.value(req, H.headers)) if g.value(req, H.headers) is not None else []:
                headers[str(g.value(h, H.fieldName))] = str(g.value(h, H.fieldValue))
            body_node, body = g.value(req, H.body), None
            if body_node is not None:
                encoding = str(g.value(body_node, C.characterEncoding) or "UTF-8")
                body = str(g.value(body_node, C.chars)).encode(encoding)
            resp = g.value(req, H.resp)
            statuses = {str(s).rsplit("StatusCode", 1)[-1] for s in g.objects(resp, M.expectedStatus)}
            form = g.value(resp, M.expectedFormat)
            boolean = g.value(resp, M.expectedBoolean)
            steps.append(Step(str(g.value(req, H.methodName)), path.partition("?")[2], headers, body, statuses,
                              str(form) if form is not None else None,
                              None if boolean is None else boolean.toPython()))
        name = str(test).rsplit("#", 1)[-1]
        kind = "update" if "update" in name else "query"
        cases.append(Case(name, steps, kind, _control(name, steps)))
    return cases


def _without(query_string: str, names: tuple[str, ...], last_only: bool) -> str:
    pairs = parse_qsl(query_string, keep_blank_values=True)
    hits = [i for i, (k, _) in enumerate(pairs) if k in names]
    drop = set(hits[-1:] if last_only else hits)
    return urlencode([p for i, p in enumerate(pairs) if i not in drop])


def strip_params(query_string: str) -> str:
    """The query string without any dataset parameter (what an endpoint that ignores them sees)."""
    return _without(query_string, DATASET_PARAMS + USING_PARAMS, last_only=False)


def _control(name: str, steps: list[Step]) -> list[Step]:
    """The control of a dataset test (see the module docstring), or [] for other tests."""
    first = steps[0]
    given = [k for k, _ in parse_qsl(first.query_string) if k in DATASET_PARAMS]
    if name.startswith("query_") and len(given) >= 2 and first.boolean:
        return [Step(first.method, _without(first.query_string, DATASET_PARAMS, last_only=True), first.headers,
                     first.body, first.statuses, first.form, False)]
    if name.startswith("update_dataset"):
        check = steps[-1]
        return [Step(first.method, _without(first.query_string, USING_PARAMS, last_only=False), first.headers,
                     first.body, first.statuses),
                Step(check.method, check.query_string, check.headers, check.body, check.statuses, check.form, False)]
    return []


@dataclass
class Endpoint:
    """Where to send queries and updates, and the headers every request carries."""

    name: str
    query_url: str
    update_url: str
    headers: dict[str, str]
    updates: bool

    def reset(self, client: httpx.Client) -> None:
        """Drop every graph and load the suite's three graphs (through the endpoint's own updates)."""
        parts = []
        for i in (1, 2, 3):
            label = f"http://kasei.us/2009/09/sparql/data/data{i}.rdf"
            parts.append(f"GRAPH <{label}> {{ {(SUITE / f'data{i}.nt').read_text()} }}")
        r = client.post(self.update_url, content=("DROP ALL ; INSERT DATA { " + " ".join(parts) + " }").encode(),
                        headers={**self.headers, "Content-Type": "application/sparql-update"})
        r.raise_for_status()


def _is_update(step: Step, kind: str, first: bool) -> bool:
    ctype = step.headers.get("content-type", "")
    if "sparql-update" in ctype or "update=" in step.query_string or (step.body or b"").startswith(b"update="):
        return True
    return kind == "update" and first and "sparql-query" not in ctype


def _check(step: Step, r: httpx.Response) -> str:
    """'' when the answer is what the step expects, else why not."""
    import pyoxigraph as ox

    status = f"{r.status_code // 100}xx"
    if status not in step.statuses:
        return f"HTTP {r.status_code} (expected {'/'.join(sorted(step.statuses))}): {r.text[:200]}"
    if step.form is None or status != "2xx":
        return ""
    ctype = r.headers.get("content-type", "").split(";")[0].strip()
    try:
        if step.form in ("boolean", "tabular"):
            fmt = ox.QueryResultsFormat.from_media_type(ctype)
            if fmt is None or (step.form == "boolean" and fmt not in (ox.QueryResultsFormat.JSON,
                                                                      ox.QueryResultsFormat.XML)):
                return f"content type {ctype!r} is not a {step.form} results format"
            answer = ox.parse_query_results(r.content, format=fmt)
            if step.boolean is not None and bool(answer) != step.boolean:
                return f"answered {bool(answer)}, expected {step.boolean}"
            if step.form == "tabular":
                list(answer)
        else:
            fmt = ox.RdfFormat.from_media_type(ctype)
            if fmt is None:
                return f"content type {ctype!r} is not an RDF format"
            list(ox.parse(r.content, format=fmt))
    except (SyntaxError, ValueError, TypeError) as e:
        return f"unreadable {ctype} answer: {e}"
    return ""


def _replay(steps: list[Step], case: Case, endpoint: Endpoint, client: httpx.Client) -> str:
    for i, step in enumerate(steps):
        url = endpoint.update_url if _is_update(step, case.kind, i == 0) else endpoint.query_url
        if step.query_string:
            url += "?" + step.query_string
        r = client.request(step.method, url, content=step.body, headers={**endpoint.headers, **step.headers})
        why = _check(step, r)
        if why:
            return f"request {i + 1}: {why}"
    return ""


def run_case(case: Case, endpoint: Endpoint, client: httpx.Client) -> dict:
    """Run one test (and its control) on ``endpoint``; {"name", "kind", "passed", "why", "control"}."""
    endpoint.reset(client)
    why = _replay(case.steps, case, endpoint, client)
    control = None
    if case.control:
        endpoint.reset(client)
        control_why = _replay(case.control, case, endpoint, client)
        control = "passed" if not control_why else f"failed ({control_why}): the dataset parameters were ignored"
        if not why and control_why:
            why = f"control {control}"
    return {"name": case.name, "kind": case.kind, "passed": not why, "why": why, "control": control}


def run_suite(endpoint: Endpoint, cases: list[Case] | None = None) -> list[dict]:
    """Every test on ``endpoint``, in manifest order."""
    cases = load_suite() if cases is None else cases
    with httpx.Client(timeout=30) as client:
        return [run_case(c, endpoint, client) for c in cases]


def summary(results: list[dict]) -> dict:
    """passed / total, query and update apart."""
    out = {}
    for kind in ("query", "update"):
        rows = [r for r in results if r["kind"] == kind]
        out[kind] = {"passed": sum(r["passed"] for r in rows), "total": len(rows)}
    out["all"] = {"passed": sum(r["passed"] for r in results), "total": len(results)}
    return out


@contextlib.contextmanager
def linkkb_endpoint(folder: Path, updates: bool = True, cors: tuple[str, ...] = (),
                    drop_all: bool = False) -> Iterator[Endpoint]:
    """``linkkb serve --kb FOLDER --token T --allow-updates`` on a free loopback port (``updates``
    False: no token, no updates; ``drop_all``: also ``--allow-drop-all``, which the suite's own
    ``DROP ALL`` resets need)."""
    from linkkb import KnowledgeBase

    if not folder.exists():
        KnowledgeBase("link", path=folder).close()
    port = free_port()
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("LINKKB_SERVE_TOKEN", None)
    extra = (["--token", TOKEN, "--allow-updates"] + (["--allow-drop-all"] if drop_all else []) if updates else []) + (["--cors", *cors] if cors else [])
    proc = subprocess.Popen([sys.executable, "-m", "linkkb.app.cli", "serve", "--quiet", "--kb", str(folder), "--port",
                             str(port), *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    try:
        wait_for_port(port, proc, "linkkb serve", timeout=60)
        url = f"http://127.0.0.1:{port}/sparql"
        yield Endpoint("linkkb serve", url, url, {"Authorization": f"Bearer {TOKEN}"} if updates else {}, updates)
    finally:
        stop(proc)


@contextlib.contextmanager
def oxigraph_endpoint(location: Path) -> Iterator[Endpoint]:
    """``oxigraph serve --location DIR`` on a free loopback port (its default graph is its own)."""
    binary = oxigraph_binary()          # fails the run when it is missing
    port = free_port()
    proc = subprocess.Popen([binary, "serve", "--location", str(location), "--bind", f"127.0.0.1:{port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_for_port(port, proc, "oxigraph serve")
        base = f"http://127.0.0.1:{port}"
        yield Endpoint("oxigraph serve", base + "/query", base + "/update", {}, True)
    finally:
        stop(proc)
