"""Request and response bodies of the HTTP service (pydantic models; they make the OpenAPI document).

Known evidence is written as in Python: ``{"class": "cup", "color": ["white", "blue"]}``, soft evidence
``{"material": {"glass": 0.7, "plastic": 0.3}}``, a list of ``[role, value]`` pairs, or the text
form ``"class=cup material=glass"``.
"""

from __future__ import annotations

from typing import Dict, List, Optional, Tuple, Union

from pydantic import BaseModel, ConfigDict, Field

Known = Union[Dict[str, Union[str, List[str], Dict[str, float]]], List[Tuple[str, str]], str]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")           # a misspelt field is a 422 naming it


class ObservationIn(_Strict):
    properties: Union[Dict[str, Union[str, List[str]]], List[Tuple[str, str]]] = Field(
        ..., description="role -> value(s), or [role, value] pairs", examples=[{"class": "cup", "material": "glass"}])
    object_id: Optional[Union[str, int]] = Field(None, description="the physical object (default: its own object)")
    instance_id: Optional[Union[str, int]] = None
    time: Optional[str] = Field(None, description="ISO 8601 time of the observation (default: now)")
    source: Optional[str] = Field(None, description="provenance: the run or sensor that made it")
    iri: Optional[str] = Field(None, description="the observation's node IRI (default: minted)")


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
    known: Optional[Known] = Field(None, description="known evidence", examples=[{"class": "cup", "material": "glass"}])
    target: Optional[Union[str, List[str]]] = Field(None, description="target role(s); several give a joint answer",
                                                    examples=["location"])
    command: Optional[str] = Field(None, description="an English command or question instead of known/target "
                                   "(needs the language adapter)", examples=["where is the wet glass cup?"])
    reasoner: Optional[str] = Field(None, description="registered reasoner (default: the server's)")
    top_k: Optional[int] = Field(10, ge=1, le=10000, description="how many values to return (null: all)")
    write: bool = Field(False, description="store the answer as predictions about `about`")
    about: Optional[str] = Field(None, description="observation IRI the written predictions are about")


class AskResponse(BaseModel):
    roles: List[str]
    values: List[Union[str, List[str]]]
    probabilities: List[float]
    reasoner: str
    predictions: List[str] = Field(default_factory=list, description="IRIs written (write=true)")
    parsed: Optional[dict] = Field(None, description="how a command was read (known, targets)")


class SearchRequest(_Strict):
    known: Known = Field(..., examples=[{"class": "cup", "material": "glass"}])
    reasoner: Optional[str] = None
    top_k: int = Field(10, ge=1, le=10000)


class SearchHit(BaseModel):
    room: str
    location: str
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
    reasoner: Optional[str] = None
    seed: int = 0
    config: Dict[str, Union[int, float, str, bool, None, List[int], List[float]]] = Field(default_factory=dict)


class TrainResponse(BaseModel):
    reasoner: str
    observations: int
    seconds: float
    saved: Optional[str] = None


class ReloadRequest(_Strict):
    reasoner: Optional[str] = None
    model_dir: Optional[str] = Field(None, description="a model folder (default: the KB folder's stored model)")


class ReloadResponse(BaseModel):
    reasoner: str
    model_dir: str


class Health(BaseModel):
    status: str
    store: str
    schema_name: str = Field(alias="schema")
    reasoner: str

    model_config = ConfigDict(populate_by_name=True)
