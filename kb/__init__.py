"""linkkb: a probabilistic knowledge base of instance-level n-ary knowledge for robots."""

from linkkb.ontology import Distribution, Observation, Query, Schema, load_schema

__version__ = "0.1.0"
__all__ = ["Distribution", "Observation", "Query", "Schema", "load_schema", "__version__"]
