"""``POST /find``: which of the KB's known objects fit a description now, and where to look.

Body: ``{"description": "the red cup" | "class=cup color=red" | {"class": "cup"}, "at": TIME?,
"reasoner": NAME?, "top_k": N?}``; answer: ``{"objects": [{"object_id", "probability", "place",
"place_probability", "last_seen"}, ...], "at": TIME}`` (an empty list when no known object matches).
Unknown words or names and bad times are 422 with the message (:meth:`KnowledgeBase.find`).
"""

from __future__ import annotations

from typing import Annotated, Any, Union

from fastapi import APIRouter, Depends
from pydantic import BaseModel, Field

from linkkb.app.service.core import Service, errors, get_service, refused

router = APIRouter(tags=["find"])
ServiceDep = Annotated[Service, Depends(get_service)]


class FindRequest(BaseModel):
    description: Union[str, dict[str, Any]] = Field(..., description="words, role=value pairs or a dict")
    at: Union[str, None] = Field(None, description="ISO-8601 time (default: the KB's latest sighting)")
    reasoner: Union[str, None] = Field(None, description="static reasoner for the habits (default cooccur)")
    top_k: int = Field(10, ge=1, le=10000)


class FoundOut(BaseModel):
    object_id: str
    probability: float
    place: dict[str, str]
    place_probability: float
    last_seen: str


class FindResponse(BaseModel):
    objects: list[FoundOut]
    at: str


@router.post("/find", response_model=FindResponse, responses=errors(400, 401, 413, 422, 503))
def find(body: FindRequest, service: ServiceDep) -> dict:
    """The known objects ranked by the probability that each matches the description now."""
    from linkkb.adapters.language.resolve import description_query
    from linkkb.memory.objects import memory_of
    from linkkb.ontology.histories import format_time

    kb = service.kb
    with refused(422, "description"), service.read_lock:
        query = (description_query(kb.schema, body.description) if isinstance(body.description, str)
                 else body.description)
        found = kb.find(query, at=body.at, reasoner=body.reasoner or "cooccur", top_k=body.top_k)
        at = body.at or format_time(memory_of(kb).time(None))
    return {"objects": [f.as_dict() for f in found], "at": at}
