"""Learning and answering: the reasoner interface, the plugin registry, the reasoners, evaluation.

Reasoners see only encoded data (``linkkb.ontology.Dataset`` / ``QueryBatch``), never RDF.
Importing this package does not import torch; the torch reasoners load when first looked up. The
names below load on first use, so reading a model folder's format (``linkkb.reasoners.base``)
does not load the registry.
"""

from importlib import import_module

__all__ = ["Reasoner", "available", "broken_plugins", "create", "get_answerer", "get_reasoner", "load_model",
           "registry"]
_WHERE = {"Reasoner": "base", "load_model": "loading", "available": "registry", "broken_plugins": "registry",
          "create": "registry", "get_answerer": "registry", "get_reasoner": "registry", "registry": "registry"}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
