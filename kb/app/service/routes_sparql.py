"""``GET|POST /sparql``: the SPARQL 1.1 protocol (:mod:`linkkb.app.service.sparql_protocol`); queries run in a
worker process stopped at ``--query-timeout``, updates only with ``--allow-updates`` and the token."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.responses import Response

from linkkb.app.service.sparql_protocol import handle

from linkkb.app.service.core import Service, errors, get_service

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
