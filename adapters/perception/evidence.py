"""What every perception adapter returns: a :class:`Reading` of one role, with provenance.

A reading is hard (one value, or several for a multi-valued role such as color) or soft. Soft
readings say which kind they are (see :mod:`linkkb.ontology.evidence`):

| adapter | output | kind |
|---|---|---|
| ``detector.detection`` (detector labels and scores) | class | likelihood (virtual evidence) |
| ``material.material_reading`` (classifier probabilities) | material | likelihood (divided by the classifier's prior, when given) |
| ``color.color_reading`` (RGB mean or region) | color | hard: the nearest color(s) in CIELAB, distances kept |
| ``readings.temperature/weight/size_from_bbox`` | temperature, weight, size | hard: the ontology's bins |

Detector scores and classifier outputs are likelihood-like: they come from one sensor that has not
seen the rest of the scene, so the KB weighs them by P(value | everything else it knows).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from linkkb.ontology import LinkKBError
from linkkb.ontology.evidence import SoftEvidence


class PerceptionError(LinkKBError):
    """Malformed sensor output: wrong shape, a value out of range, scores that are not probabilities."""


@dataclass(frozen=True)
class Reading:
    """One sensor's evidence about one role of one object.

    ``values``: hard values (one, or several for a multi-valued role); ``soft``: soft evidence
    instead. ``sensor``: its name (``thermometer``, ``yolo-coco``); ``confidence``: the sensor's own
    confidence in [0, 1] (provenance only); ``time``: ISO-8601; ``detail``: what produced it (raw
    reading, distances, unmapped labels) for the record."""

    role: str
    sensor: str
    values: tuple[str, ...] = ()
    soft: SoftEvidence | None = None
    confidence: float = 1.0
    time: str | None = None
    detail: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if bool(self.values) == (self.soft is not None):
            raise PerceptionError(f"a reading of {self.role!r} from {self.sensor!r} needs either values or soft evidence")
        if not 0.0 <= float(self.confidence) <= 1.0:
            raise PerceptionError(f"confidence of {self.sensor!r} is {self.confidence}; it must be in [0, 1]")

    @property
    def hard(self) -> bool:
        return self.soft is None
