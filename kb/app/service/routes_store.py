"""``/store``: the SPARQL 1.1 Graph Store HTTP Protocol (:mod:`linkkb.app.service.graph_store`);
reads for everyone with the token, writes only with ``--allow-updates``, each one checked update."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request
from fastapi.responses import Response

from linkkb.app.service.core import Service, errors, get_service
from linkkb.app.service.graph_store import handle

router = APIRouter(tags=["graph store"])
ServiceDep = Annotated[Service, Depends(get_service)]
GRAPH_TYPES = ("text/turtle", "application/n-triples", "application/rdf+xml", "application/ld+json",
               "application/n-quads", "application/trig")
PARAMS = [{"name": "default", "in": "query", "required": False, "allowEmptyValue": True,
           "description": "the store's own default graph (give this or graph)", "schema": {"type": "string"}},
          {"name": "graph", "in": "query", "required": False,
           "description": "the IRI of a named graph (give this or default)", "schema": {"type": "string"}}]
BODY = {"requestBody": {"required": False, "content": {
    **{t: {"schema": {"type": "string"}} for t in GRAPH_TYPES},
    "multipart/form-data": {"schema": {"type": "object"}}}}}
GRAPH = {200: {"description": "the graph, in the format Accept asks for (Turtle without one)",
               "content": {t: {"schema": {"type": "string"}} for t in GRAPH_TYPES}}}
WRITTEN = {201: {"description": "a new graph was made (POST /store: its IRI in Location)"},
           204: {"description": "the graph was written or removed"}}
READ_ERRORS = errors(400, 401, 404, 406, 503, by_reference=True)
WRITE_ERRORS = errors(400, 401, 403, 404, 413, 415, 503, by_reference=True)


@router.get("/store", response_class=Response, operation_id="graph_store_get", responses={**GRAPH, **READ_ERRORS},
            openapi_extra={"parameters": PARAMS})
async def store_get(request: Request, service: ServiceDep) -> Response:
    """A graph of the store (``?default`` or ``?graph=IRI``)."""
    return await handle(request, service)


@router.put("/store", response_class=Response, operation_id="graph_store_put", responses={**WRITTEN, **WRITE_ERRORS},
            openapi_extra={"parameters": PARAMS, **BODY})
async def store_put(request: Request, service: ServiceDep) -> Response:
    """Replace a graph with the body (checked as a SPARQL update is; needs --allow-updates)."""
    return await handle(request, service)


@router.post("/store", response_class=Response, operation_id="graph_store_post",
             responses={**WRITTEN, **WRITE_ERRORS}, openapi_extra={"parameters": PARAMS, **BODY})
async def store_post(request: Request, service: ServiceDep) -> Response:
    """Add the body to a graph; without ``default`` / ``graph``: to a new graph (its IRI in Location)."""
    return await handle(request, service)


@router.delete("/store", response_class=Response, operation_id="graph_store_delete",
               responses={**WRITTEN, **WRITE_ERRORS}, openapi_extra={"parameters": PARAMS})
async def store_delete(request: Request, service: ServiceDep) -> Response:
    """Remove a graph (the default graph: empty it)."""
    return await handle(request, service)


@router.api_route("/store/{path:path}", methods=["GET", "PUT", "POST", "DELETE"], response_class=Response,
                  include_in_schema=False)
async def store_direct(request: Request, service: ServiceDep) -> Response:
    """Direct identification: the graph whose IRI is this URL."""
    return await handle(request, service)
