"""Write a generated world (``linkkb.ontology.generators.family``) in every input format the KB reads.

``write_world_files(world, folder)`` writes, named by the world (``world-7``):

- ``world-7.schema.json``: the world's schema (its name lets ``bayes`` rebuild the network);
- ``world-7.jsonl``: role-value lines;
- ``world-7.pkl``: the raw LINK pickle, a tuple ``(object_data, object_instance_data)`` of dicts as
  the paper's public code reads it, with raw role names (``purity``, ``specific_place``,
  ``spatial_distribution``). Object-level roles are stored with the object (its most frequent report);
  an instance that reports another value (label noise) or lacks the role (``None``) overrides the
  key in its own dict, which the loader's merge ``{**object, **instance}`` applies, so every
  observation reads back exactly. Keys outside LINK's fields are read when the schema is given
  (``--schema world-7.schema.json``);
- ``world-7.ttl`` and ``world-7.nq``: RDF, through a KB's export.

Read any of them back with ``linkkb.io.sources.load_observations([path], schema=<schema.json>)``, or
``linkkb evaluate --data world-7.pkl --schema world-7.schema.json --reasoners bayes,...``.
"""

from __future__ import annotations

import json
import pickle
from collections import Counter
from pathlib import Path
from typing import Sequence

from linkkb.ontology import Observation
from linkkb.ontology.jsonl import write_jsonl
from linkkb.ontology.generators.family import RAW_NAMES, World

FORMATS = ("jsonl", "pkl", "ttl", "nq")


def link_pickle_dicts(world: World, observations: Sequence[Observation] | None = None) -> tuple[dict, dict]:
    """``(object_data, object_instance_data)`` of a world's observations in LINK's raw layout."""
    observations = world.observations if observations is None else observations
    multi = {r.name for r in world.roles if r.kind == "multi"}
    object_roles = [r.name for r in world.roles if r.level == "object"]
    raw = {r.name: RAW_NAMES.get(r.name, r.name) for r in world.roles}

    def fields(o: Observation, roles: Sequence[str]) -> dict:
        d = o.as_dict()
        return {raw[r]: (d[r] if r in multi else d[r][0]) if r in d else None for r in roles}

    by_object: dict[str, list[Observation]] = {}
    for o in observations:
        by_object.setdefault(str(o.object_id), []).append(o)
    object_data: dict = {}
    for oid, obs in by_object.items():
        reports = [fields(o, object_roles) for o in obs]
        common = {}
        for key in reports[0]:
            seen = Counter(json.dumps(r[key]) for r in reports if r[key] is not None)
            common[key] = json.loads(seen.most_common(1)[0][0]) if seen else None
        object_data[int(oid)] = {"id": int(oid), "name": f"object {oid}",
                                 **{k: v for k, v in common.items() if v is not None}}
    instances: dict = {}
    situation_roles = [r.name for r in world.roles if r.level == "situation"]
    for o in observations:
        oid = int(o.object_id)
        own = fields(o, object_roles)
        base = object_data[oid]
        override = {k: v for k, v in own.items() if base.get(k) != v}
        sit = {k: v for k, v in fields(o, situation_roles).items() if v is not None}
        instances[o.instance_id] = {"id": oid, "iid": o.instance_id, **sit, **override,
                                    "state_description": ""}
    return object_data, instances


def write_link_pickle(world: World, path: str | Path) -> Path:
    """The world as a LINK ``object_data.pkl`` (temp file + rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(pickle.dumps(link_pickle_dicts(world), protocol=4))
    tmp.replace(path)
    return path


def write_world_files(world: World, folder: str | Path, formats: Sequence[str] = FORMATS) -> dict[str, Path]:
    """Write the world's schema and its observations in each of ``formats``; returns format -> path
    (``"schema"`` -> the schema JSON)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    unknown = sorted(set(formats) - set(FORMATS))
    if unknown:
        raise ValueError(f"unknown world file format {unknown[0]!r}; use {', '.join(FORMATS)}")
    out = {"schema": folder / f"{world.name}.schema.json"}
    out["schema"].write_text(json.dumps(world.schema.to_dict(), indent=1) + "\n")
    if "jsonl" in formats:
        out["jsonl"] = folder / f"{world.name}.jsonl"
        write_jsonl(out["jsonl"], world.observations)
    if "pkl" in formats:
        out["pkl"] = write_link_pickle(world, folder / f"{world.name}.pkl")
    rdf = [f for f in formats if f in ("ttl", "nq")]
    if rdf:
        from linkkb.knowledge_base import KnowledgeBase

        kb = KnowledgeBase(world.schema, name=world.name)
        kb.observe(world.observations, source=f"generator-{world.name}")
        for f in rdf:
            out[f] = kb.export(folder / f"{world.name}.{f}", predictions=False)
        kb.close()
    return out
