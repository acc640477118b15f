"""Read the raw LINK pickle (``object_data.pkl``) safely, exactly as the paper's public code reads it.

The file is a pickled tuple ``(object_data, object_instance_data)`` of two dicts. Each situated
instance is merged with its object; every field except id, iid, name, state_description and image
becomes (role, value) pairs, one per list element, duplicates collapsing. The raw names purity,
spatial_distribution and specific_place become cleanliness, fullness and location. price, weight and
size (x*y*z) are binned into three values by the 33rd and 66th percentile over all situated instances
(numpy's linear interpolation), with strict ``<``.

Keys outside the paper's fields are ignored and reported, unless the caller names them as roles
(``roles``: the role names and aliases of the schema the data is read under), so that data in LINK's
layout with more roles (a generated world's ``finish``, ``lighting``) is read whole.

Loading never runs code: the unpickler refuses every global (class or function), so only plain
dicts, lists, tuples, strings, numbers, booleans and None can be built.
"""

from __future__ import annotations

import io
import pickle
from pathlib import Path
from typing import Iterable

import numpy as np

from linkkb.ontology import DataFormatError, Observation

SKIPPED = {"id", "iid", "name", "state_description", "image"}
RENAMED = {"purity": "cleanliness", "spatial_distribution": "fullness", "specific_place": "location"}
OBJECT_FIELDS = {"class", "material", "color", "transparency", "dimension", "physical_property", "shape"}
INSTANCE_FIELDS = {"room", "dampness", "temperature", *RENAMED}
BINNED = {"price": ("cheap", "medium", "expensive"), "weight": ("light", "medium", "heavy"),
          "size": ("small", "medium", "large")}
KNOWN = SKIPPED | OBJECT_FIELDS | INSTANCE_FIELDS | set(BINNED)


class SafeUnpickler(pickle.Unpickler):
    """An unpickler that builds only builtin containers and scalars: every global is refused."""

    def find_class(self, module: str, name: str):  # noqa: D401
        raise pickle.UnpicklingError(f"refusing to load global {module}.{name}: the LINK pickle holds "
                                     "only dicts, lists, strings and numbers")


def safe_load(data: bytes, where: str = "pickle") -> object:
    """Unpickle without ever calling a class or function; :class:`DataFormatError` otherwise."""
    try:
        return SafeUnpickler(io.BytesIO(data)).load()
    except pickle.UnpicklingError as e:
        raise DataFormatError(f"{where}: unsafe or invalid pickle: {e}") from None
    except (EOFError, ValueError, TypeError, AttributeError, IndexError, KeyError, MemoryError) as e:
        raise DataFormatError(f"{where}: not a readable pickle: {type(e).__name__}: {e}") from None


def read_link_pickle(path: str | Path, roles: Iterable[str] = ()) -> tuple[list[Observation], set[str]]:
    """(observations, unknown keys) of a LINK pickle; unknown keys are ignored and reported, except
    the keys listed in ``roles``, which are read as roles of that name."""
    path = Path(path)
    data = safe_load(path.read_bytes(), str(path))
    if not (isinstance(data, tuple) and len(data) == 2 and all(isinstance(d, dict) for d in data)):
        raise DataFormatError(f"{path}: expected a tuple (object_data, object_instance_data) of two dicts, "
                              f"got {type(data).__name__}")
    return convert(*data, where=str(path), roles=roles)


def convert(object_data: dict, object_instance_data: dict, where: str = "pickle", roles: Iterable[str] = ()
            ) -> tuple[list[Observation], set[str]]:
    """The paper's conversion of the two raw dicts into observations (keys in ``roles`` are read as
    roles too)."""
    known = KNOWN | (set(roles) - SKIPPED - set(BINNED))
    unknown: set[str] = set()
    merged: list[tuple[str, str, dict]] = []
    for iid, inst in object_instance_data.items():
        if not isinstance(inst, dict) or "id" not in inst:
            raise DataFormatError(f"{where}: instance {iid!r} is not a dict with an object 'id'")
        obj = object_data.get(inst["id"])
        if not isinstance(obj, dict):
            raise DataFormatError(f"{where}: instance {iid!r} refers to object {inst['id']!r}, which is missing")
        fields = {**obj, **inst}
        unknown.update(k for k in fields if k not in known)
        merged.append((str(inst["id"]), str(inst.get("iid", iid)), fields))

    readings = {k: [] for k in BINNED}
    for _, _, fields in merged:
        for k in BINNED:
            x = _reading(fields.get(k), k, where)
            if x is not None:
                readings[k].append(x)
    edges = {k: np.percentile(np.asarray(v, dtype=np.float64), [33, 66]) for k, v in readings.items() if v}

    observations = []
    for object_id, instance_id, fields in merged:
        pairs: list[tuple[str, str]] = []
        for key, value in fields.items():
            if key in SKIPPED or key not in known or value is None:
                continue
            if key in BINNED:
                x = _reading(value, key, where)
                if x is not None:
                    pairs.append((key, _bin(x, edges[key], BINNED[key])))
                continue
            role = RENAMED.get(key, key)
            for v in value if isinstance(value, (list, tuple, set)) else [value]:
                if v is not None and str(v).strip():
                    pairs.append((role, str(v).strip()))
        observations.append(Observation(tuple(dict.fromkeys(pairs)), object_id, instance_id))
    return observations, unknown


def _reading(value: object, key: str, where: str) -> float | None:
    """A continuous reading: a number, or for size the product x*y*z of a list."""
    if value is None:
        return None
    try:
        if isinstance(value, (list, tuple)):
            return float(np.prod([float(x) for x in value]))
        return float(value)
    except (TypeError, ValueError):
        raise DataFormatError(f"{where}: {key} must be a number (size: [x, y, z]), got {value!r}") from None


def _bin(x: float, edges: np.ndarray, labels: tuple[str, str, str]) -> str:
    if x < edges[0]:
        return labels[0]
    if x < edges[1]:
        return labels[1]
    return labels[2]
