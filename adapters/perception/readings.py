"""Continuous readings -> values through the ontology's bins (``lk:binEdges``, strict ``<`` as in
LINK: a reading exactly on an edge falls in the upper bin).

- temperature in degrees C (-50..300 C accepted; a probe outside that range is broken);
- weight in g or kg, up to ``max_kg`` (1000 kg by default: more is not an object a robot weighs,
  most likely a unit or sensor fault);
- size from a bounding box (x, y, z) in metres: its volume in m3, as the LINK data bins size.
"""

from __future__ import annotations

import math
from typing import Sequence

from linkkb.ontology import Schema, load_schema

from .evidence import PerceptionError, Reading

TEMPERATURE_RANGE = (-50.0, 300.0)
WEIGHT_UNITS = {"g": 1e-3, "kg": 1.0}
MAX_KG = 1000.0


def _number(x, what: str, sensor: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise PerceptionError(f"{sensor}: {what} is {x!r}, not a number")
    if math.isnan(x) or math.isinf(x):
        raise PerceptionError(f"{sensor}: {what} is {x}")
    return float(x)


def _bin(schema: Schema, role: str, reading: float, sensor: str, raw: dict, time: str | None) -> Reading:
    value = schema.role(role).bin(reading)
    return Reading(role, sensor, values=(value,), time=time, detail={**raw, "binned": reading,
                                                                      "edges": list(schema.role(role).bins.edges)})


def temperature(celsius: float, sensor: str = "thermometer", schema: "str | Schema" = "link",
                time: str | None = None) -> Reading:
    c = _number(celsius, "the temperature", sensor)
    lo, hi = TEMPERATURE_RANGE
    if not lo <= c <= hi:
        raise PerceptionError(f"{sensor}: {c:g} C is outside {lo:g}..{hi:g} C; check the probe and the unit (C, not F or K)")
    return _bin(load_schema(schema), "temperature", c, sensor, {"celsius": c}, time)


def weight(amount: float, unit: str = "kg", sensor: str = "scale", schema: "str | Schema" = "link",
           time: str | None = None, max_kg: float = MAX_KG) -> Reading:
    if unit not in WEIGHT_UNITS:
        raise PerceptionError(f"{sensor}: unknown weight unit {unit!r}; use g or kg")
    x = _number(amount, "the weight", sensor)
    if x < 0:
        raise PerceptionError(f"{sensor}: a weight of {x:g} {unit} is negative")
    kg = x * WEIGHT_UNITS[unit]
    if kg > max_kg:
        raise PerceptionError(f"{sensor}: a weight of {x:g} {unit} is implausible (more than {max_kg:g} kg); "
                              "check the unit and the sensor, or raise max_kg")
    return _bin(load_schema(schema), "weight", kg, sensor, {"amount": x, "unit": unit, "kg": kg}, time)


def size_from_bbox(box: Sequence[float], sensor: str = "depth-camera", schema: "str | Schema" = "link",
                   time: str | None = None) -> Reading:
    """``box``: the object's extent (x, y, z) in metres; binned by volume (m3)."""
    if isinstance(box, (str, bytes)) or not hasattr(box, "__len__") or len(box) != 3:
        raise PerceptionError(f"{sensor}: a bounding box is three extents (x, y, z) in metres, got {box!r}")
    dims = [_number(d, "a box extent", sensor) for d in box]
    if any(d <= 0 for d in dims):
        raise PerceptionError(f"{sensor}: box extents must be positive metres, got {dims}")
    if any(d > 10 for d in dims):
        raise PerceptionError(f"{sensor}: an extent of {max(dims):g} m is not a household object; are these millimetres?")
    volume = dims[0] * dims[1] * dims[2]
    return _bin(load_schema(schema), "size", volume, sensor, {"box_m": dims, "volume_m3": volume}, time)
