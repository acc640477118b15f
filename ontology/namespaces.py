"""Vocabulary IRIs as constants (rdflib-namespace style), so no IRI string is spelled twice.

Plain strings: this module must not import rdflib, so that ``import linkkb`` stays fast.
"""

from __future__ import annotations

LK = "https://w3id.org/linkkb/ontology#"
VAL = "https://w3id.org/linkkb/value/"
SCHEMA = "https://w3id.org/linkkb/schema/"
PROV = "http://www.w3.org/ns/prov#"
RDF = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
SKOS = "http://www.w3.org/2004/02/skos/core#"
XSD = "http://www.w3.org/2001/XMLSchema#"

RDF_TYPE = RDF + "type"

# classes
OBSERVATION = LK + "Observation"
PREDICTION = LK + "Prediction"
ROLE = LK + "Role"
VALUE = LK + "Value"
RUN = LK + "Run"

# observation and prediction properties
OF_OBJECT = LK + "ofObject"
INSTANCE_ID = LK + "instanceId"
ABOUT = LK + "about"
PRED_ROLE = LK + "role"
PRED_VALUE = LK + "value"
PROBABILITY = LK + "probability"
RANK = LK + "rank"
KNOWN = LK + "known"          # a prediction's evidence: the value IRIs it was conditioned on
PROV_GENERATED_BY = PROV + "wasGeneratedBy"
PROV_GENERATED_AT = PROV + "generatedAtTime"
PROV_ACTIVITY = PROV + "Activity"
PROV_USED = PROV + "used"
LABEL = RDFS + "label"

# properties of a run node (a prov:Activity)
REASONER = LK + "reasoner"
REASONER_VERSION = LK + "reasonerVersion"
MODEL_HASH = LK + "modelHash"

# sensor readings behind an observation (PROV-O)
SENSOR_READING = LK + "SensorReading"
REPORTED_VALUE = LK + "reportedValue"
CONFIDENCE = LK + "confidence"
PROV_ATTRIBUTED_TO = PROV + "wasAttributedTo"
PROV_AGENT = PROV + "Agent"

# literal datatypes
XSD_DATETIME = XSD + "dateTime"
XSD_DOUBLE = XSD + "double"
XSD_INTEGER = XSD + "integer"

# named graphs
OBSERVED_GRAPH = "urn:linkkb:observed"
PREDICTED_GRAPH = "urn:linkkb:predicted"

# node IRI prefixes (IRIs, never blank nodes: remote SPARQL stores reject them)
OBS_PREFIX = "urn:linkkb:obs:"
PRED_PREFIX = "urn:linkkb:pred:"
OBJECT_PREFIX = "urn:linkkb:object:"
RUN_PREFIX = "urn:linkkb:run:"
SENSOR_PREFIX = "urn:linkkb:sensor:"
READING_PREFIX = "urn:linkkb:reading:"


def role_iri(role: str) -> str:
    """IRI of a role property, e.g. ``lk:location``."""
    return LK + role


def value_iri(role: str, value: str) -> str:
    """IRI of a value; a value belongs to exactly one role (``val:price/medium``)."""
    return f"{VAL}{role}/{value}"
