"""The console: one offline web page at ``/`` (``console/``: plain HTML, CSS and JavaScript, no build
step, no CDN) and the read-only endpoints it needs beyond the service's own.

==================================  ===============================================================
``GET /``                           the page (no data in it, so it needs no token; it asks for one)
``GET /console/static/...``         its script, style sheet and the vendored Swagger UI
``GET /console/objects``            known objects, filtered (``q`` words, ``class``) and paged
``GET /console/objects/{id}``       one object's observations, oldest first
``GET /console/home``               the places shaded by P(object there), the planner's order
``GET /console/status``             data version, counts, stored models (stale?), sources
``GET /docs``                       Swagger UI from the package's own copy (works offline; it
                                    sends the token the console keeps in the browser)
==================================  ===============================================================

Asking (an object's place now or ``at`` a time too), finding and SPARQL go to the service's own
``/ask``, ``/find`` and ``/sparql``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Optional

from fastapi import APIRouter, Depends, FastAPI, Query
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel
from starlette.concurrency import run_in_threadpool

from linkkb.app.service.console_data import ObjectIndex, health, history_rows
from linkkb.app.service.core import Service, ServiceError, errors, get_service, refused

ASSETS = Path(__file__).with_name("console")
router = APIRouter(tags=["console"])
ServiceDep = Annotated[Service, Depends(get_service)]


class ObjectPage(BaseModel):
    total: int
    offset: int
    objects: list[dict[str, Any]]
    classes: list[str]


class Predicted(BaseModel):
    at: Optional[str]
    reasoner: str
    places: dict[str, dict[str, Any]]


class ObjectHistory(BaseModel):
    object_id: str
    observations: list[dict[str, Any]]


def index_of(service: Service) -> ObjectIndex:
    """The service's object index, made on first use and rebuilt when the data version moves."""
    index = getattr(service, "console_index", None)
    if index is None:
        index = service.console_index = ObjectIndex()
    return index.refresh(service.kb, service.read_lock)


@router.get("/console/objects", response_model=ObjectPage, responses=errors(400, 401, 422, 503))
async def objects(service: ServiceDep, q: str = "", cls: Annotated[Optional[str], Query(alias="class")] = None,
                  offset: Annotated[int, Query(ge=0)] = 0, limit: Annotated[int, Query(ge=1, le=1000)] = 50) -> dict:
    """Known objects whose id, class or last place hold every word of ``q``, one page of them."""
    index = await run_in_threadpool(index_of, service)
    total, rows = index.page(q, cls, offset, limit)
    return {"total": total, "offset": offset, "objects": [r.as_dict() for r in rows], "classes": index.classes}


def _predicted(service: Service, ids: list[str], reasoner: Optional[str]) -> dict:
    """The most probable place now of each of ``ids`` (the object memory's answer for every known
    object at once, as ``/find`` ranks them; objects it has no time-stamped sighting of are left out)."""
    from linkkb.app.service.routes_find import memory_model
    from linkkb.memory.objects import memory_of

    kb, wanted = service.kb, set(ids)
    reasoner = memory_model(service, reasoner)
    with refused(422, "reasoner"), service.read_lock:
        found = kb.find({}, reasoner=reasoner, top_k=None) if wanted else []
        memory = memory_of(getattr(kb, "facts", kb))
        memory.refresh()
        at = memory.at_text(memory.time(None)) if found else None
    places = {f.object_id: {**f.place, "probability": float(f.place_probability)}
              for f in found if f.object_id in wanted}
    return {"at": at, "reasoner": reasoner, "places": places}


@router.get("/console/predicted", response_model=Predicted, responses=errors(400, 401, 409, 422, 503))
async def predicted(service: ServiceDep, ids: Annotated[str, Query(max_length=6000)] = "",
                    reasoner: Optional[str] = None) -> dict:
    """The predicted place now (room, location and its probability) of each object in ``ids`` (comma
    separated), for the list's last column."""
    wanted = [i for i in ids.split(",") if i][:1000]
    return await run_in_threadpool(_predicted, service, wanted, reasoner)


@router.get("/console/objects/{object_id}", response_model=ObjectHistory, responses=errors(400, 401, 422, 503))
def history(object_id: str, service: ServiceDep) -> dict:
    """Every observation of one object, oldest first; an unknown id is 422 naming the nearest ids."""
    with service.read_lock:
        obs = service.kb.observations(object_id)
    if not obs:
        from linkkb.ontology import suggest

        near = suggest(object_id, [r.object_id for r in index_of(service).rows])
        hint = f"; did you mean {' or '.join(repr(n) for n in near)}?" if near else ""
        raise ServiceError(422, f"no object {object_id[:80]!r} in this KB{hint}", "object_id")
    return {"object_id": object_id, "observations": history_rows(obs)}


def _home(service: Service, object_id: str, at: Optional[str], reasoner: Optional[str]) -> dict:
    from linkkb.app.service.console_home import home_view
    from linkkb.app.service.routes_find import checked_time, memory_model

    checked_time(at)
    reasoner = memory_model(service, reasoner)
    seen = index_of(service).places
    with refused(422, "object"), service.read_lock:
        return {**home_view(service.kb, object_id, at, reasoner, seen), "reasoner": reasoner}


@router.get("/console/home", responses=errors(400, 401, 409, 422, 503))
async def home(service: ServiceDep, object: str, at: Optional[str] = None, reasoner: Optional[str] = None
               ) -> dict:
    """The places (rooms and their locations) shaded by P(``object`` there) and the planner's order."""
    return await run_in_threadpool(_home, service, object, at, reasoner)


@router.get("/console/status", responses=errors(400, 401, 503))
async def status(service: ServiceDep) -> dict:
    """Data version, counts, stored models and whether each is stale, the sources of observations."""
    from linkkb.app.service.routes_find import memory_model
    from linkkb.store.base import PREFIXES

    def read() -> dict:
        index = index_of(service)
        with service.read_lock:
            out = health(service.kb, index)
        return {**out, "reasoner": service.default_reasoner(), "allow_updates": service.allow_updates,
                "token_required": service.token is not None, "prefixes": dict(PREFIXES),
                "memory_reasoner": memory_model(service, None), "roles": list(service.kb.schema.role_names),
                "place_roles": list(service.kb.schema.domain.place_roles)}
    return await run_in_threadpool(read)


def _page() -> HTMLResponse:
    return HTMLResponse((ASSETS / "index.html").read_text(encoding="utf-8"))


def _docs() -> HTMLResponse:
    return HTMLResponse((ASSETS / "docs.html").read_text(encoding="utf-8"))


def install(app: FastAPI) -> None:
    """Serve the console on ``app``: the page, its assets, its endpoints, and /docs from local files
    (FastAPI's own /docs and /redoc load their scripts from a CDN, so they are replaced)."""
    app.router.routes[:] = [r for r in app.router.routes if getattr(r, "path", None) not in ("/docs", "/redoc")]
    app.add_api_route("/", _page, methods=["GET"], include_in_schema=False)
    app.add_api_route("/docs", _docs, methods=["GET"], include_in_schema=False)
    app.mount("/console/static", StaticFiles(directory=ASSETS), name="console-static")
    app.include_router(router)
