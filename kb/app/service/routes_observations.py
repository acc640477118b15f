"""``POST /observations`` (add, one transaction a request) and ``GET /observations`` (list, paged)."""

from __future__ import annotations

from typing import Annotated, Optional

from fastapi import APIRouter, Depends, Query
from fastapi.responses import JSONResponse

from ..service_schemas import ObservationList, ObserveRequest, ObserveResponse
from .core import Service, get_service, refused

router = APIRouter(tags=["observations"])
ServiceDep = Annotated[Service, Depends(get_service)]


@router.post("/observations", response_model=ObserveResponse, status_code=201)
def observe(body: ObserveRequest, service: ServiceDep) -> JSONResponse:
    """Store a batch of observations: all of them or, on any error, none."""
    from linkkb.ontology import Observation

    obs = []
    for o in body.observations:
        props = o.properties
        pairs = ([(r, v) for r, vs in props.items() for v in ([vs] if isinstance(vs, str) else vs)]
                 if isinstance(props, dict) else [tuple(p) for p in props])
        obs.append(Observation.make(pairs, o.object_id, o.instance_id, o.time, o.source, o.iri))
    with refused(422, "observations"), service.write_lock:
        iris = service.kb.observe(obs)
    return JSONResponse(status_code=201, content={"added": len(iris), "iris": iris})


@router.get("/observations", response_model=ObservationList)
def list_observations(service: ServiceDep, object_id: Optional[str] = None, latest: bool = False,
                      limit: Annotated[Optional[int], Query(ge=0)] = None,
                      offset: Annotated[int, Query(ge=0)] = 0) -> JSONResponse:
    """Stored observations, optionally of one object (``latest``: its current state only)."""
    with service.read_lock:
        obs = service.kb.observations(object_id, latest=latest)
    page = obs[offset:offset + limit] if limit is not None else obs[offset:]
    return JSONResponse({"total": len(obs), "observations": [
        {"iri": o.iri, "object_id": o.object_id, "instance_id": o.instance_id, "time": o.time,
         "source": o.source, "properties": [list(p) for p in o.pairs]} for o in page]})
