"""``POST /observations`` (add, one transaction a request; ``Idempotency-Key`` makes a retry safe) and
``GET /observations`` (list, paged).

A client that sends ``Idempotency-Key: K`` gets observation IRIs made from K and the batch's content,
so when it retries a batch whose response it lost, the service finds those IRIs already stored and
answers as the first time (201, the same IRIs, ``Idempotent-Replayed: true``) without storing it
again. The rule lives in the KB, so it holds across restarts of the service. K reused with another
batch is refused (422) while the service runs."""

from __future__ import annotations

import hashlib
import json
import re
from typing import Annotated, Optional

from fastapi import APIRouter, Depends, Header, Query
from fastapi.responses import JSONResponse

from linkkb.app.service.schemas import ObservationList, ObserveRequest, ObserveResponse
from linkkb.app.service.core import Service, ServiceError, errors, get_service, refused

router = APIRouter(tags=["observations"])
ServiceDep = Annotated[Service, Depends(get_service)]
KEY_OK = re.compile(r"[\x21-\x7e]{1,255}")
IRI_PREFIX = "urn:linkkb:obs:key-"
MAX_KEYS = 10_000


def _digest(body: ObserveRequest) -> str:
    return hashlib.sha256(json.dumps(body.model_dump(mode="json"), sort_keys=True).encode()).hexdigest()


def _check_key(service: Service, key: str, digest: str) -> None:
    """422 if ``key`` was used with another batch; remembers the last MAX_KEYS keys."""
    keys = service.idempotency_keys
    with service.write_lock:
        seen = keys.get(key)
        if seen is not None and seen != digest:
            raise ServiceError(422, f"Idempotency-Key {key[:40]!r} was already used with another batch; use a "
                                    "new key for a new batch", "Idempotency-Key")
        keys[key] = digest
        keys.move_to_end(key)
        while len(keys) > MAX_KEYS:
            keys.popitem(last=False)


def _observations(body: ObserveRequest, key: str | None, digest: str) -> list:
    from linkkb.ontology import LinkKBError, Observation
    from linkkb.facts.rdf import normalise_time

    obs = []
    for i, o in enumerate(body.observations):
        try:
            normalise_time(o.time)
        except LinkKBError as e:
            raise ServiceError(422, f"observations[{i}]: {e}", f"observations.{i}.time") from None
        props = o.properties
        pairs = ([(r, v) for r, vs in props.items() for v in ([vs] if isinstance(vs, str) else vs)]
                 if isinstance(props, dict) else [tuple(p) for p in props])
        iri = o.iri
        if iri is None and key is not None:
            iri = IRI_PREFIX + hashlib.sha256(f"{key}\0{digest}\0{i}".encode()).hexdigest()[:32]
        obs.append(Observation.make(pairs, o.object_id, o.instance_id, o.time, o.source, iri))
    return obs


@router.post("/observations", response_model=ObserveResponse, status_code=201,
             responses=errors(400, 401, 413, 422, 503))
def observe(body: ObserveRequest, service: ServiceDep,
            idempotency_key: Annotated[Optional[str], Header(
                description="any 1-255 visible ASCII characters; a retry with the same key and batch is "
                            "stored once")] = None) -> JSONResponse:
    """Store a batch of observations: all of them or, on any error, none."""
    if idempotency_key is not None and not KEY_OK.fullmatch(idempotency_key):
        raise ServiceError(400, "Idempotency-Key must be 1-255 visible ASCII characters (a UUID, say)",
                           "Idempotency-Key")
    digest = _digest(body)
    if idempotency_key is not None:
        _check_key(service, idempotency_key, digest)
    obs = _observations(body, idempotency_key, digest)
    with refused(422, "observations"), service.write_lock:
        if idempotency_key is not None:
            iris = [o.iri for o in obs]
            if service.kb.held(iris) == set(iris):
                return JSONResponse(status_code=201, content={"added": len(iris), "iris": iris},
                                    headers={"Idempotent-Replayed": "true"})
        iris = service.kb.observe(obs)
    return JSONResponse(status_code=201, content={"added": len(iris), "iris": iris})


@router.get("/observations", response_model=ObservationList, responses=errors(400, 401, 422, 503))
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
