"""The JSON Lines role-value format: one observation a line.

``{"object_id": 17, "instance_id": 301, "properties": [["class", "cup"], ["color", "clear"]]}``
Optional keys: ``time`` (ISO-8601), ``source``, ``iri`` (the observation node; exports write it so that
re-importing an export adds nothing).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Iterable

from .errors import DataFormatError
from .files import atomic_write
from .types import Observation


def read_jsonl(path: str | Path) -> list[Observation]:
    """All observations of a file; a malformed line raises with its line number, nothing returned.

    Roles are strings; values are strings (numbers are read as their text, for roles whose values
    are readings); ``object_id`` / ``instance_id`` are strings or integers; ``time``, ``source`` and
    ``iri`` are strings. Anything else (null, true, objects, NaN) is an error naming the line.
    """
    out = []
    path = Path(path)
    if path.is_dir():
        raise DataFormatError(f"{path} is a directory, not a data file")
    try:
        f = path.open(encoding="utf-8")
    except OSError as e:
        raise DataFormatError(f"cannot read {path}: {e.strerror or e}") from None
    with f:
        n = 0
        try:
            for n, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    out.append(parse_line(line))
                except (json.JSONDecodeError, ValueError) as e:
                    raise DataFormatError(f"{path}:{n}: malformed observation: {e}") from None
        except UnicodeDecodeError:
            raise DataFormatError(f"{path}:{n + 1}: not UTF-8 text (is it a JSON Lines file?)") from None
    return out


def parse_line(line: str) -> Observation:
    """One JSON Lines observation; ValueError names what is wrong."""
    d = json.loads(line)
    if not isinstance(d, dict):
        raise ValueError(f"a line must be a JSON object, not {_kind(d)}")
    if "properties" not in d:
        raise ValueError("missing key 'properties'")
    props = d["properties"]
    if not isinstance(props, list):
        raise ValueError("'properties' must be a list of [role, value] pairs")
    if not props:
        raise ValueError("'properties' is empty: an observation needs at least one [role, value] pair")
    pairs = []
    for p in props:
        if type(p) is list and len(p) == 2:
            role, value = p
            if type(role) is str and type(value) is str and role.strip() and value.strip():
                pairs.append((role, value))         # the common case, checked in one step
                continue
        else:
            raise ValueError("'properties' must be a list of [role, value] pairs")
        if not isinstance(role, str) or not role.strip():
            raise ValueError(f"a role must be a non-empty string, not {_kind(role)}")
        pairs.append((role, _value(role, value)))
    for key in ("time", "source", "iri"):
        if d.get(key) is not None and not isinstance(d[key], str):
            raise ValueError(f"'{key}' must be a string, not {_kind(d[key])}")
    oid, iid = _id(d, "object_id"), _id(d, "instance_id")
    return Observation(tuple(pairs), None if oid is None else str(oid), None if iid is None else str(iid),  # checked
                       d.get("time"), d.get("source"), d.get("iri"))                                  # above


def _value(role: str, v: object) -> str:
    if isinstance(v, str) and v.strip():
        return v
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return str(v)
    raise ValueError(f"value of {role!r} must be a string (or a number for a reading), not {_kind(v)}")


def _id(d: dict, key: str) -> object:
    v = d.get(key)
    if v is None or isinstance(v, int) and not isinstance(v, bool) or isinstance(v, str) and v.strip():
        return v
    raise ValueError(f"'{key}' must be a string or an integer, not {_kind(v)}")


def _kind(v: object) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and not math.isfinite(v):
        return repr(v)
    if isinstance(v, str):
        return "an empty string"
    return f"{type(v).__name__} {json.dumps(v)[:40]}"


def observation_to_json(o: Observation) -> dict:
    d: dict = {"object_id": o.object_id, "instance_id": o.instance_id, "properties": [list(p) for p in o.pairs]}
    if o.iri:
        d["iri"] = o.iri            # so a re-import of an export is recognised (see KnowledgeBase.import_file)
    if o.time:
        d["time"] = o.time
    if o.source:
        d["source"] = o.source
    return d


def write_jsonl(path: str | Path, observations: Iterable[Observation]) -> int:
    """Write observations; returns how many. Written to a temp file and renamed (never half-written,
    no temporary file left on failure)."""
    n = 0
    with atomic_write(path) as f:
        for o in observations:
            f.write(json.dumps(observation_to_json(o)) + "\n")
            n += 1
    return n
