"""``GET /health``, ``GET /metrics``, ``GET /reasoners``: what the service is and how it is doing."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends
from fastapi.responses import PlainTextResponse

from linkkb.app.service.schemas import Health, ReasonerOut
from linkkb.app.service.core import Service, errors, get_service

router = APIRouter(tags=["meta"])
ServiceDep = Annotated[Service, Depends(get_service)]


@router.get("/health", response_model=Health, responses=errors(400))
def health(service: ServiceDep) -> dict:
    """Liveness; never needs the token."""
    kb = service.kb
    return {"status": "ok", "store": kb.store.kind, "schema": kb.schema.name, "reasoner": service.default_reasoner()}


@router.get("/metrics", response_class=PlainTextResponse, responses=errors(400, 401, 503, by_reference=True))
def metrics(service: ServiceDep) -> PlainTextResponse:
    """Prometheus text: requests, latency, asks, ask batch sizes, observations."""
    with service.read_lock:
        n = len(service.kb)
    return PlainTextResponse(service.metrics.text(n), media_type="text/plain; version=0.0.4")


@router.get("/reasoners", response_model=list[ReasonerOut], responses=errors(400, 401))
def reasoners(service: ServiceDep) -> list[dict]:
    """The registered reasoners, and whether the KB folder holds a trained model of each."""
    from linkkb.reasoners.registry import available

    stored = set(service.kb.stored_models())
    return [{"name": i.name, "version": i.version, "package": i.package, "description": i.description,
             "stored": i.name in stored} for i in available()]
