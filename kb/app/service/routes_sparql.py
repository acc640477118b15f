"""``GET|POST /sparql``: the SPARQL 1.1 protocol; queries read-only, updates only with the token."""

from __future__ import annotations

from typing import Annotated, Any, Optional

from fastapi import APIRouter, Depends, Request
from fastapi.responses import JSONResponse, Response

from linkkb.ontology import LinkKBError
from linkkb.store import IRI, nt_iri, nt_literal

from .core import TOKEN_ENV, Service, ServiceError, errors, get_service, refused
from .workers import run_stoppable

router = APIRouter(tags=["sparql"])
ServiceDep = Annotated[Service, Depends(get_service)]
XSD = "http://www.w3.org/2001/XMLSchema#"
RESULTS = {200: {"description": "SELECT and ASK: SPARQL results; CONSTRUCT and DESCRIBE: a graph",
                 "content": {"application/sparql-results+json": {"schema": {"type": "object"}},
                             "application/n-triples": {"schema": {"type": "string"}}}}}
TEXT = {"type": "string", "description": "a SPARQL 1.1 query or update"}
BODY = {"requestBody": {"required": True, "content": {
    "application/sparql-query": {"schema": {**TEXT, "description": "a SPARQL 1.1 query"}},
    "application/sparql-update": {"schema": {**TEXT, "description": "a SPARQL 1.1 update (needs the token)"}},
    "application/x-www-form-urlencoded": {"schema": {
        "type": "object", "properties": {"query": TEXT, "update": TEXT}}}}}}


def _sparql_term(v: Any) -> dict:
    if isinstance(v, IRI):
        return {"type": "uri", "value": str(v)}
    if isinstance(v, bool):
        return {"type": "literal", "value": "true" if v else "false", "datatype": XSD + "boolean"}
    if isinstance(v, int):
        return {"type": "literal", "value": str(v), "datatype": XSD + "integer"}
    if isinstance(v, float):
        return {"type": "literal", "value": repr(v), "datatype": XSD + "double"}
    if isinstance(v, str) and v.startswith("_:"):
        return {"type": "bnode", "value": v[2:]}
    return {"type": "literal", "value": str(v)}


def _nt_term(v: Any) -> str:
    if isinstance(v, IRI):
        return nt_iri(v)
    if isinstance(v, str) and v.startswith("_:"):
        return v
    t = _sparql_term(v)
    return nt_literal(t["value"], t.get("datatype"))


def _sparql_query(service: Service, text: str) -> Response:
    with refused(400, "query"), service.read_lock:
        # a worker process is the time limit; a remote store's query keeps the KB's own
        result = service.kb.sparql(text, timeout=None if service.forks else service.query_timeout)
    if isinstance(result, bool):
        return JSONResponse({"head": {}, "boolean": result}, media_type="application/sparql-results+json")
    if hasattr(result, "variables"):
        names = result.variables
        bindings = [{n: _sparql_term(row[n]) for n in names if row.get(n) is not None} for row in result]
        return JSONResponse({"head": {"vars": names}, "results": {"bindings": bindings}},
                            media_type="application/sparql-results+json")
    body = "".join(f"{_nt_term(s)} {_nt_term(p)} {_nt_term(o)} .\n" for s, p, o in result)
    return Response(body, media_type="application/n-triples")


def _sparql_update(service: Service, text: str) -> Response:
    with refused(400, "update", (LinkKBError, SyntaxError, ValueError, OSError), "the update was refused: "), \
            service.write_lock:
        service.kb.store.update(text)
    return Response(status_code=204)


def _stoppable_query(service: Service, text: str) -> Response:
    """The query answered in a worker process that is killed past ``--query-timeout`` (503)."""
    return run_stoppable(lambda: _sparql_query(service, text), service.query_timeout, service.write_lock,
                         "the SPARQL query", fork=service.forks)


@router.get("/sparql", response_class=Response, responses={**RESULTS, **errors(400, 401, 422, 503, by_reference=True)})
def sparql_get(service: ServiceDep, query: Optional[str] = None) -> Response:
    """A SPARQL query by GET (``?query=``)."""
    if not query:
        raise ServiceError(400, "GET /sparql needs a query parameter (updates go by POST)", "query")
    return _stoppable_query(service, query)


@router.post("/sparql", response_class=Response, openapi_extra=BODY,
             responses={**RESULTS, 204: {"description": "the update was applied"},
                        **errors(400, 401, 403, 413, 415, 503, by_reference=True)})
async def sparql_post(request: Request, service: ServiceDep) -> Response:
    """A SPARQL query or update by POST (directly, or URL-encoded)."""
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    raw = await request.body()
    query = update = None
    if ctype == "application/sparql-query":
        query = raw.decode("utf-8", "replace")
    elif ctype == "application/sparql-update":
        update = raw.decode("utf-8", "replace")
    elif ctype == "application/x-www-form-urlencoded":
        from urllib.parse import parse_qs

        form = parse_qs(raw.decode("utf-8", "replace"))
        query = (form.get("query") or [None])[0]
        update = (form.get("update") or [None])[0]
    else:
        raise ServiceError(415, f"unsupported content type {ctype!r}: use application/sparql-query, "
                                "application/sparql-update or application/x-www-form-urlencoded", "content-type")
    from starlette.concurrency import run_in_threadpool

    if update is not None:
        if not service.token:
            raise ServiceError(403, "SPARQL updates need the write token: start the server with --token "
                                    f"(or {TOKEN_ENV}) and send it as 'Authorization: Bearer TOKEN'", "update")
        return await run_in_threadpool(_sparql_update, service, update)
    if not query:
        raise ServiceError(400, "POST /sparql needs a query or an update", "query")
    return await run_in_threadpool(_stoppable_query, service, query)
