"""Request and response bodies of the HTTP service (pydantic models; they make the OpenAPI document).

Known evidence is written as in Python: ``{"class": "cup", "color": ["white", "blue"]}``, soft evidence
``{"material": {"glass": 0.7, "plastic": 0.3}}``, a list of ``[role, value]`` pairs, or the text
form ``"class=cup material=glass"``.
"""

from __future__ import annotations

from typing import Annotated, Any, Dict, List, Optional, Tuple, Union

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StrictStr, StringConstraints

# Numbers and flags are strict: ``{"seed": false}`` or ``{"top_k": "3"}`` is a 422, never read as 0 or 3.
Probability = Annotated[StrictFloat, Field(ge=0)]
Known = Union[Dict[StrictStr, Union[StrictStr, List[StrictStr], Dict[StrictStr, Probability]]],
              List[Tuple[StrictStr, StrictStr]], StrictStr]
# An object or instance id is a non-blank string or an integer, as in a JSON Lines import (true is refused).
Id = Union[Annotated[str, StringConstraints(strict=True, pattern=r"\S")], StrictInt]
ConfigValue = Union[StrictBool, StrictInt, StrictFloat, StrictStr, None, List[StrictInt], List[StrictFloat]]


class ErrorOut(BaseModel):
    """Every error the service answers: what is wrong, naming the choice nearest to a valid one, and
    the request field it is about (null when it is about no single field)."""

    error: str = Field(..., description="what is wrong and how to put it right")
    field: Optional[str] = Field(None, description="the request field, e.g. observations.0.properties")
    detail: Optional[List[Dict[str, Any]]] = Field(None, description="every validation error (422 only)")


class _Strict(BaseModel):
    # a misspelt field is a 422 naming it; so are NaN and Infinity (json.loads reads them, JSON has none)
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ObservationIn(_Strict):
    properties: Union[Annotated[Dict[StrictStr, Union[StrictStr, List[StrictStr]]], Field(min_length=1)],
                      Annotated[List[Tuple[StrictStr, StrictStr]], Field(min_length=1)]] = Field(
        ..., description="role -> value(s), or [role, value] pairs", examples=[{"class": "cup", "material": "glass"}])
    object_id: Optional[Id] = Field(None, description="the physical object (default: its own object)")
    instance_id: Optional[Id] = None
    time: Optional[StrictStr] = Field(None, description="ISO 8601 time of the sighting (none: an untimed "
                                      "observation, which informs the object's habits, never its last sighting)")
    source: Optional[StrictStr] = Field(None, description="provenance: the run or sensor that made it")
    iri: Optional[StrictStr] = Field(None, description="the observation's node IRI (default: minted)")


class ObserveRequest(_Strict):
    observations: List[ObservationIn] = Field(..., min_length=1)


class ObserveResponse(BaseModel):
    added: int
    iris: List[str]


class ObservationOut(BaseModel):
    iri: str
    object_id: Optional[str]
    instance_id: Optional[str]
    time: Optional[str]
    source: Optional[str]
    properties: List[Tuple[str, str]]


class ObservationList(BaseModel):
    total: int
    observations: List[ObservationOut]


class AskRequest(_Strict):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, json_schema_extra={"examples": [
        {"known": {"class": "cup", "material": "glass"}, "target": "color"},
        {"command": "where is the wet glass cup?"}]})   # whole requests: command and known/target exclude each other
    known: Optional[Known] = Field(None, description="known evidence", examples=[{"class": "cup", "material": "glass"}])
    target: Optional[Union[StrictStr, List[StrictStr]]] = Field(None, description="target role(s); several give a joint answer",
                                                    examples=["color"])
    command: Optional[StrictStr] = Field(None, description="an English command or question instead of known/target "
                                   "(needs the language adapter)", examples=["where is the wet glass cup?"])
    reasoner: Optional[StrictStr] = Field(None, description="registered reasoner (default: the server's --reasoner, "
                                          "else the KB's most recently trained model, else cooccur)")
    top_k: Optional[StrictInt] = Field(10, ge=1, le=10000, description="how many values to return (null: all)")
    write: StrictBool = Field(False, description="store the answer as predictions about `about`")
    about: Optional[StrictStr] = Field(None, description="observation IRI the written predictions are about")
    object: Optional[Id] = Field(None, description="a known object: the answer is about it, from its history")
    at: Optional[StrictStr] = Field(None, description="with object: ISO-8601 time (default: the KB's latest sighting)")


class AskResponse(BaseModel):
    roles: List[str]
    values: List[Union[str, List[str]]]
    probabilities: List[float]
    reasoner: str
    predictions: List[str] = Field(default_factory=list, description="IRIs written (write=true)")
    parsed: Optional[dict] = Field(None, description="how a command was read (known, targets)")
    object_id: Optional[str] = Field(None, description="object asks: the object")
    at: Optional[str] = Field(None, description="object asks: the time answered for")
    last_seen: Optional[str] = Field(None, description="object asks: latest sighting at or before at")
    conflicts: Optional[Dict[str, List[str]]] = Field(None, description="object asks: conflicting reports")
    untimed: Optional[bool] = Field(None, description="object asks: known only from untimed observations")
    note: Optional[str] = Field(None, description="object asks: what the answer rests on")


class SearchRequest(_Strict):
    known: Known = Field(..., examples=[{"class": "cup", "material": "glass"}])
    reasoner: Optional[StrictStr] = None
    top_k: StrictInt = Field(10, ge=1, le=10000)


class SearchHit(BaseModel):
    """One place to look: a value for each of the schema's search targets (in a household
    ``{"room": "kitchen", "location": "in sink", "probability": 0.4}``)."""

    model_config = ConfigDict(extra="allow")
    probability: float


class SearchResponse(BaseModel):
    hits: List[SearchHit]
    mode: str
    reasoner: str


class ReasonerOut(BaseModel):
    name: str
    version: str
    package: str
    description: str
    stored: bool = Field(description="the KB folder holds a trained model of it")


class TrainRequest(_Strict):
    reasoner: Optional[StrictStr] = Field(None, description="registered reasoner (default: the server's --reasoner, "
                                          "else auto, chosen on the KB's own validation objects)")
    seed: StrictInt = Field(0, ge=0, lt=2**32)
    config: Dict[StrictStr, ConfigValue] = Field(default_factory=dict, description="the reasoner's options")


class TrainResponse(BaseModel):
    reasoner: str
    observations: int
    seconds: float
    saved: Optional[str] = None


class ReloadRequest(_Strict):
    reasoner: Optional[StrictStr] = None
    model_dir: Optional[StrictStr] = Field(None, max_length=1024, description="a model folder inside the KB "
                                           "folder's models/ "
                                           "(default: the KB folder's stored model of the reasoner)")


class ReloadResponse(BaseModel):
    reasoner: str
    model_dir: str


class Health(BaseModel):
    status: str
    store: str
    schema_name: str = Field(alias="schema")
    reasoner: str

    model_config = ConfigDict(populate_by_name=True)
