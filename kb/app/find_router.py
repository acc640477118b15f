"""``POST /find``: which of the KB's known objects fit a description now, and where to look.

Body: ``{"description": "the red cup" | "class=cup color=red" | {"class": "cup"}, "at": TIME?,
"reasoner": NAME?, "top_k": N?}``; answer: ``{"objects": [{"object_id", "probability", "place",
"place_probability", "last_seen"}, ...], "at": TIME}`` (an empty list when no known object matches).
Unknown words or names, and bad times, are 422 with the message (the service's error handlers).
"""

from __future__ import annotations

from typing import Any, Union

from fastapi import APIRouter
from pydantic import BaseModel, Field


class FindRequest(BaseModel):
    description: Union[str, dict[str, Any]] = Field(..., description="words, role=value pairs or a dict")
    at: Union[str, None] = Field(None, description="ISO-8601 time (default: the KB's latest sighting)")
    reasoner: Union[str, None] = Field(None, description="static reasoner for the habits (default cooccur)")
    top_k: int = Field(10, ge=1, le=10000)


def find_router(kb: Any, lock: Any) -> APIRouter:
    """The router; ``lock`` is the service's read lock (a context manager)."""
    from linkkb.adapters.language.resolve import description_query
    from linkkb.ontology.histories import format_time

    router = APIRouter()

    @router.post("/find")
    def find(body: FindRequest) -> dict:
        with lock:
            query = (description_query(kb.schema, body.description) if isinstance(body.description, str)
                     else body.description)
            found = kb.find(query, at=body.at, reasoner=body.reasoner or "cooccur", top_k=body.top_k)
            at = body.at or format_time(kb.memory().time(None))
        return {"objects": [f.as_dict() for f in found], "at": at}

    return router
