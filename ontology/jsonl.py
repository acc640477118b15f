"""The JSON Lines role-value format: one observation a line.

``{"object_id": 17, "instance_id": 301, "properties": [["class", "cup"], ["color", "clear"]]}``
Optional keys: ``time`` (ISO-8601), ``source``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

from .errors import DataFormatError
from .types import Observation


def read_jsonl(path: str | Path) -> list[Observation]:
    """All observations of a file; a malformed line raises with its line number, nothing returned."""
    out = []
    path = Path(path)
    with path.open(encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                d = json.loads(line)
                props = d["properties"]
                if not isinstance(props, list) or not all(isinstance(p, list) and len(p) == 2 for p in props):
                    raise ValueError("'properties' must be a list of [role, value] pairs")
                out.append(Observation.make([(str(r), str(v)) for r, v in props], d.get("object_id"),
                                            d.get("instance_id"), d.get("time"), d.get("source")))
            except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as e:
                what = f"missing key {e}" if isinstance(e, KeyError) else str(e)
                raise DataFormatError(f"{path}:{n}: malformed observation: {what}") from None
    return out


def observation_to_json(o: Observation) -> dict:
    d: dict = {"object_id": o.object_id, "instance_id": o.instance_id, "properties": [list(p) for p in o.pairs]}
    if o.time:
        d["time"] = o.time
    if o.source:
        d["source"] = o.source
    return d


def write_jsonl(path: str | Path, observations: Iterable[Observation]) -> int:
    """Write observations; returns how many. Written to a temp file and renamed (never half-written)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    n = 0
    with tmp.open("w", encoding="utf-8") as f:
        for o in observations:
            f.write(json.dumps(observation_to_json(o)) + "\n")
            n += 1
    tmp.replace(path)
    return n
