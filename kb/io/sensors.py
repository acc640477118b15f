"""Observations from sensors, with the provenance of each reading (PROV-O).

    <urn:linkkb:obs:..>      prov:wasGeneratedBy <urn:linkkb:run:perception-..> .
    <urn:linkkb:run:perception-..> a prov:Activity ; prov:used <urn:linkkb:reading:..> .
    <urn:linkkb:reading:..>  a lk:SensorReading ; lk:role lk:temperature ;
        lk:reportedValue val:temperature/cold ; lk:confidence 0.9 ;
        prov:wasAttributedTo <urn:linkkb:sensor:thermometer> ; prov:generatedAtTime "..."^^xsd:dateTime .
    <urn:linkkb:sensor:thermometer> a prov:Agent ; rdfs:label "thermometer" .

Readings are duck-typed (``role``, ``sensor``, ``confidence``, ``time``, ``values``): the KB does not
import the perception adapters that make them. Everything is validated and turned into N-Quads
before the store is touched; the observation and its provenance go in one write.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

from linkkb.ontology import DataFormatError, Observation
from linkkb.ontology import namespaces as ns

from linkkb.facts.rdf import new_iri, normalise_time, now, segment
from linkkb.ontology.namespaces import (CONFIDENCE, LABEL, PROV_AGENT, PROV_ATTRIBUTED_TO, READING_PREFIX,
                                        REPORTED_VALUE, SENSOR_PREFIX, SENSOR_READING, XSD_DATETIME, XSD_DOUBLE)
from linkkb.store.base import nt_iri, nt_literal

if TYPE_CHECKING:
    from linkkb.facts.core import Facts


def observe_readings(facts: "Facts", observation: Observation, readings: Sequence, run: str | None = None) -> str:
    """Store ``observation`` (already merged from ``readings``) with one PROV-O node per reading."""
    if not readings:
        raise DataFormatError("observe_readings needs the readings the observation came from")
    run_name = run or new_iri("perception-").rsplit(":", 1)[-1]
    run_iri = ns.RUN_PREFIX + segment(run_name)       # the run node itself is written by observe()
    g = nt_iri(ns.OBSERVED_GRAPH)
    lines: list[str] = []
    stamp = now()
    for r in readings:
        node = nt_iri(new_iri(READING_PREFIX))
        sensor = nt_iri(SENSOR_PREFIX + segment(str(r.sensor)))
        role = facts.schema.role(r.role).name
        lines.append(f"{nt_iri(run_iri)} {nt_iri(ns.PROV_USED)} {node} {g} .\n")
        lines.append(f"{node} {nt_iri(ns.RDF_TYPE)} {nt_iri(SENSOR_READING)} {g} .\n")
        lines.append(f"{node} {nt_iri(ns.PRED_ROLE)} {nt_iri(ns.role_iri(role))} {g} .\n")
        for v in getattr(r, "values", ()) or ():
            gid = facts.schema.value_id(role, v)
            lines.append(f"{node} {nt_iri(REPORTED_VALUE)} {nt_iri(facts.encoder.value_iris[gid])} {g} .\n")
        lines.append(f"{node} {nt_iri(CONFIDENCE)} {nt_literal(repr(float(r.confidence)), XSD_DOUBLE)} {g} .\n")
        lines.append(f"{node} {nt_iri(PROV_ATTRIBUTED_TO)} {sensor} {g} .\n")
        lines.append(f"{node} {nt_iri(ns.PROV_GENERATED_AT)} "
                     f"{nt_literal(normalise_time(r.time) or stamp, XSD_DATETIME)} {g} .\n")
        lines.append(f"{sensor} {nt_iri(ns.RDF_TYPE)} {nt_iri(PROV_AGENT)} {g} .\n")
        lines.append(f"{sensor} {nt_iri(LABEL)} {nt_literal(str(r.sensor))} {g} .\n")
    obs = Observation(observation.pairs, observation.object_id, observation.instance_id,
                      observation.time or stamp, run_name, observation.iri)
    from linkkb.io.ingest import ingest, numbered

    return ingest(facts, numbered([obs]), extra_lines=lines, keep_nodes=True, total=1).nodes[0]
