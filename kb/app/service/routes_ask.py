"""``POST /ask`` (a query or an English command -> a distribution) and ``POST /search`` (object search)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends
from fastapi.responses import JSONResponse

from linkkb.ontology import LinkKBError, Query

from linkkb.app.service.schemas import AskRequest, AskResponse, SearchRequest, SearchResponse
from linkkb.app.service.core import Service, ServiceError, errors, get_service, refused
from linkkb.app.service.workers import run_stoppable

router = APIRouter(tags=["ask"])
ServiceDep = Annotated[Service, Depends(get_service)]


def query_of(known: Any, target: Any) -> Query:
    """The query of a request's ``known`` and ``target``; 422 naming the field that is wrong."""
    if target is None or target == [] or target == "":
        raise ServiceError(422, "a query needs a target role (target: a role name or a list of them)",
                           "target")
    try:
        return Query.make(known if known is not None else {}, target)
    except LinkKBError as e:
        raise ServiceError(422, str(e), "known") from None


def joint_cost(schema: Any, query: Query) -> int:
    """The value combinations a joint answer enumerates: the product of the target roles' value counts
    (0 when a target is not a role of the schema: the ask then reports that)."""
    cost = 1
    for t in query.targets:
        try:
            sl = schema.role_slice(schema.role_id(t))
        except LinkKBError:
            return 0
        cost *= sl.stop - sl.start
    return cost


def check_budget(service: Service, query: Query) -> None:
    """422 when a joint query spans more value combinations than the server's ``--max-joint``."""
    if len(query.targets) < 2:
        return
    cost = joint_cost(service.kb.schema, query)
    if cost > service.max_joint:
        raise ServiceError(422, f"a joint answer over {' x '.join(query.targets)} spans {cost:,} value combinations, "
                                f"over this server's budget of {service.max_joint:,} (--max-joint); ask for fewer "
                                f"target roles at once, e.g. {list(query.targets[:2])}", "target")


def answer_apart(service: Service, query: Query, name: str, top_k: int | None) -> Any:
    """A joint or soft-evidence ask, answered in a worker process (so it neither holds the batch of
    simple asks nor outlives ``--query-timeout``); at most ``service.joint_slots`` at a time."""
    with service.read_lock:
        service.kb.reasoner(name)           # loaded (or trained) here, so every worker finds it ready
    if not service.joint_slots.acquire(timeout=service.query_timeout):
        raise ServiceError(503, "every worker for joint asks is busy; retry later", None)
    try:
        return run_stoppable(lambda: service.answer_batch([query], name, top_k)[0], service.query_timeout,
                             service.write_lock, "the joint ask")       # answers touch no store: any kind forks
    finally:
        service.joint_slots.release()


def distribution_json(d: Any) -> dict:
    """A :class:`Distribution` as the JSON body of an answer."""
    values = [list(v) if isinstance(v, tuple) else v for v in d.values]
    return {"roles": list(d.roles), "values": values, "probabilities": [float(p) for p in d.probs],
            "reasoner": d.reasoner}


async def _write_answer(service: Service, query: Query, name: str, body: AskRequest, parsed: dict | None
                        ) -> JSONResponse:
    """Answer and store the answer as predictions about ``body.about``; the IRIs written come back."""
    from starlette.concurrency import run_in_threadpool

    if not body.about:
        raise ServiceError(422, "write=true needs about: the observation IRI the predictions are about", "about")
    kb = service.kb

    def write() -> tuple:
        with service.write_lock:
            before = {p["iri"] for p in kb.predictions(body.about)}
            d = kb.ask(query, reasoner=name, top_k=body.top_k, write=True, about=body.about)
            return d, [p["iri"] for p in kb.predictions(body.about) if p["iri"] not in before]
    with refused(422, "about"):
        d, written = await run_in_threadpool(write)
    return JSONResponse({**distribution_json(d), "predictions": written, "parsed": parsed})


@router.post("/ask", response_model=AskResponse, responses=errors(400, 401, 409, 413, 422, 500, 503))
async def ask(body: AskRequest, service: ServiceDep) -> JSONResponse:
    """Answer a query (``known`` + ``target``) or an English ``command`` with a ranked distribution."""
    parsed = None
    if body.command is not None:
        if body.known is not None or body.target is not None:
            raise ServiceError(422, "give either command or known/target, not both", "command")
        query, parsed = service.parse_command(body.command)
    else:
        query = query_of(body.known, body.target)
    if body.object is not None or body.at is not None:       # object memory (routes_find)
        from starlette.concurrency import run_in_threadpool

        from linkkb.app.service.routes_find import ask_object

        return JSONResponse(await run_in_threadpool(ask_object, service, query, body.object, body.at,
                                                    body.reasoner, body.top_k))
    name = body.reasoner or service.default_reasoner()
    check_budget(service, query)
    if body.write:
        return await _write_answer(service, query, name, body, parsed)
    with refused(422, "command" if parsed is not None else "known"):
        if len(query.targets) > 1 or any(not isinstance(v, str) for _, v in query.known):
            from starlette.concurrency import run_in_threadpool

            d = await run_in_threadpool(answer_apart, service, query, name, body.top_k)
        else:
            d = await service.batcher.ask(query, name, body.top_k)
    out = distribution_json(d)
    if parsed is not None:
        out["parsed"] = parsed
    return JSONResponse(out)


@router.post("/search", response_model=SearchResponse, responses=errors(400, 401, 413, 422, 500, 503))
def search(body: SearchRequest, service: ServiceDep) -> JSONResponse:
    """Ranked places (the schema's search targets, e.g. room and location) for a description of an object."""
    name = body.reasoner or service.default_reasoner()
    with refused(422, "known"), service.read_lock:
        r = service.kb.search(body.known, reasoner=name, top_k=body.top_k)
    hits = [h.as_dict() for h in r.hits]
    return JSONResponse({"hits": hits, "mode": r.mode, "reasoner": r.reasoner})
