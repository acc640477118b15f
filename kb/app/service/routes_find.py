"""``POST /find`` (which of the KB's known objects fit a description, and where to look) and the
object-anchored ``POST /ask`` (``object`` / ``at``): the service's object memory routes.

``/find`` body: ``{"description": "the red cup" | "class=cup color=red" | {"class": "cup"}, "at": TIME?,
"reasoner": NAME?, "top_k": N?}``; answer: ``{"objects": [{"object_id", "probability", "place",
"place_probability", "last_seen", "untimed", "note"}, ...], "at": TIME | null, "reason": TEXT | null}``
(``reason`` says why nothing matched when ``objects`` is empty). The JSON shapes are listed in
docs/object-memory.md. Unknown words or names are 422 naming ``description``, a bad time 422 naming
``at``; a static reasoner that is neither stored nor cheap to train is 409 with the command that
trains it (a training inside a request would outlive ``--query-timeout``).
"""

from __future__ import annotations

from typing import Annotated, Any, Optional, Union

from fastapi import APIRouter, Depends
from pydantic import BaseModel, ConfigDict, Field, StrictStr

from linkkb.app.service.core import Service, ServiceError, errors, get_service, refused

router = APIRouter(tags=["find"])
ServiceDep = Annotated[Service, Depends(get_service)]


class FindRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")

    description: Union[StrictStr, dict[StrictStr, Any]] = Field(..., description="words, role=value pairs or a dict",
                                                                examples=["class=cup"])
    at: Optional[StrictStr] = Field(None, description="ISO-8601 time (default: the KB's latest sighting)")
    reasoner: Optional[StrictStr] = Field(None, description="static reasoner for the habits (default: the "
                                                            "KB's stored static model, else cooccur)")
    top_k: int = Field(10, ge=1, le=10000)


class FoundOut(BaseModel):
    object_id: str
    probability: float
    place: dict[str, str]
    place_probability: float
    last_seen: Optional[str] = Field(None, description="latest sighting at or before at (null: untimed only)")
    untimed: bool = Field(False, description="known only from untimed observations: placed by its habits")
    note: str = Field("", description="why it ranks where it does (ties) or what the answer rests on")


class FindResponse(BaseModel):
    objects: list[FoundOut]
    at: Optional[str] = Field(None, description="the time answered for (null: no observation has a time)")
    reason: Optional[str] = Field(None, description="why no known object matched (objects empty)")


def memory_model(service: Service, reasoner: Optional[str]) -> str:
    """The static reasoner name for a memory request: 409 when it would have to be trained at length."""
    from linkkb.memory.defaults import memory_reasoner_name, untrained

    with refused(422, "reasoner"):
        name = memory_reasoner_name(service.kb.models, reasoner)
        why = untrained(service.kb.models, name)
    if why:
        raise ServiceError(409, why, "reasoner")
    return name


def checked_time(at: Optional[str]) -> None:
    """422 naming ``at`` when it is not an ISO-8601 time."""
    from linkkb.ontology.histories import parse_time

    if at is not None:
        with refused(422, "at"):
            parse_time(at)


@router.post("/find", response_model=FindResponse, responses=errors(400, 401, 409, 413, 422, 503))
def find(body: FindRequest, service: ServiceDep) -> dict:
    """The known objects ranked by the probability that each matches the description now."""
    from linkkb.memory.defaults import description_query
    from linkkb.memory.objects import memory_of

    kb = service.kb
    checked_time(body.at)
    name = memory_model(service, body.reasoner)
    with refused(422, "description"), service.read_lock:
        query = description_query(kb.schema, body.description)
    with refused(422, "at"), service.read_lock:
        found = kb.find(query, at=body.at, reasoner=name, top_k=body.top_k)
        memory = memory_of(kb.facts)
        at = body.at or memory.at_text(memory.time(None))
        n = len(memory.ids)
    reason = None if found else (
        "the KB holds no observations of known objects" if not n else
        f"none of the {n} known objects gives the description a probability above zero at {at}")
    return {"objects": [f.as_dict() for f in found], "at": at, "reason": reason}


def ask_object(service: Service, query: Any, object_id: Any, at: Optional[str], reasoner: Optional[str],
               top_k: Optional[int]) -> dict:
    """``POST /ask`` with ``object`` / ``at``: the known object's answer, with what it rests on."""
    checked_time(at)
    if object_id is None:
        raise ServiceError(422, "at needs object: a time asks about a known object's history", "at")
    from linkkb.ontology import LinkKBError

    schema = service.kb.schema
    with refused(422, "target"):
        for t in query.targets:
            schema.role_id(t)
    with refused(422, "known"):
        for r, v in query.known:
            schema.value_id(r, v) if isinstance(v, str) else schema.role_id(r)
    name = memory_model(service, reasoner)
    try:
        with service.read_lock:
            d = service.kb.ask(query, object=str(object_id), at=at, reasoner=name)
    except LinkKBError as e:
        raise ServiceError(422, str(e), "at" if "before the first sighting" in str(e) else "object") from None
    out = d.as_dict()
    k = len(d.values) if top_k is None else top_k
    values = [list(v) if isinstance(v, tuple) else v for v in d.values[:k]]
    return {"roles": list(d.roles), "values": values, "probabilities": [float(p) for p in d.probs[:k]],
            "reasoner": d.reasoner, **{f: out[f] for f in ("object_id", "at", "last_seen", "conflicts",
                                                          "untimed", "note")}}
