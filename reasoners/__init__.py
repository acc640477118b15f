"""Learning and answering: the reasoner interface, the plugin registry, the reasoners, evaluation.

Reasoners see only encoded data (``linkkb.ontology.Dataset`` / ``QueryBatch``), never RDF.
Importing this package does not import torch; the torch reasoners load when first looked up.
"""

from .base import Reasoner
from .loading import load_model
from .registry import available, broken_plugins, create, get_answerer, get_reasoner, registry

__all__ = ["Reasoner", "available", "broken_plugins", "create", "get_answerer", "get_reasoner", "load_model",
           "registry"]
