"""``GET|POST /sparql``: the SPARQL 1.1 protocol (:mod:`linkkb.app.service.sparql_protocol`); queries run in a
worker process stopped at ``--query-timeout``, updates only with ``--allow-updates`` and the token."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request
from fastapi.responses import JSONResponse, Response

from linkkb.app.service.sparql_protocol import handle
from linkkb.store.base import StoreError

from linkkb.app.service.core import Service, ServiceError, errors, get_service

router = APIRouter(tags=["sparql"])
ServiceDep = Annotated[Service, Depends(get_service)]
RESULT_TYPES = ("application/sparql-results+json", "application/sparql-results+xml", "text/csv",
                "text/tab-separated-values", "text/turtle", "application/n-triples", "application/n-quads",
                "application/trig", "application/rdf+xml")
RESULTS = {200: {"description": "SELECT and ASK: SPARQL results; CONSTRUCT and DESCRIBE: a graph, in the "
                                "format the Accept header asks for",
                 "content": {t: {"schema": {"type": "string"}} for t in RESULT_TYPES}}}
TEXT = {"type": "string", "description": "a SPARQL 1.1 query or update"}
GRAPHS = {"type": "array", "items": {"type": "string"}}
BODY = {"requestBody": {"required": False, "content": {
    "application/sparql-query": {"schema": {**TEXT, "description": "a SPARQL 1.1 query"}},
    "application/sparql-update": {"schema": {**TEXT, "description": "a SPARQL 1.1 update (needs "
                                                                     "--allow-updates and the token)"}},
    "application/x-www-form-urlencoded": {"schema": {
        "type": "object", "properties": {"query": TEXT, "update": TEXT, "default-graph-uri": GRAPHS,
                                         "named-graph-uri": GRAPHS, "using-graph-uri": GRAPHS,
                                         "using-named-graph-uri": GRAPHS}}}}}}


RESPONSES = {**RESULTS, **errors(400, 401, 406, 413, 415, 503, by_reference=True)}


@router.get("/sparql", response_class=Response, operation_id="sparql_query",
            responses={**RESPONSES, 200: {**RESULTS[200], "description": RESULTS[200]["description"] + "; without a "
                                          "query: the SPARQL 1.1 Service Description of this endpoint"}})
async def sparql_get(request: Request, service: ServiceDep) -> Response:
    """A SPARQL query by ``GET ?query=`` (without one: the endpoint's service description)."""
    return await handle(request, service)


@router.post("/sparql", response_class=Response, openapi_extra=BODY, operation_id="sparql_query_or_update",
             responses={**RESPONSES, 204: {"description": "the update was applied"}, **errors(403, by_reference=True)})
async def sparql_post(request: Request, service: ServiceDep) -> Response:
    """A SPARQL query or update by POST, as the SPARQL 1.1 Protocol says."""
    return await handle(request, service)


class SparqlFastPath:
    """Pure ASGI middleware, innermost: ``GET`` and ``POST /sparql`` go straight to the protocol
    handler, past FastAPI's routing and dependency stack (the routes above remain for the OpenAPI
    document). It sits inside the token, payload and CORS middleware, so those still apply; an error
    the handler does not answer itself becomes the same JSON body the app's handlers write."""

    def __init__(self, app: Any, service: Service) -> None:
        self.app, self.service = app, service

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["path"] != "/sparql" or scope["method"] not in ("GET", "POST"):
            return await self.app(scope, receive, send)
        try:
            response = await handle(Request(scope, receive), self.service)
        except StoreError as e:
            response = JSONResponse(status_code=503, content={"error": str(e), "field": None})
        except ServiceError as e:
            response = JSONResponse(status_code=e.status, content={"error": e.message, "field": e.field},
                                    headers=e.headers)
        await response(scope, receive, send)
