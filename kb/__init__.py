"""linkkb: a probabilistic knowledge base of instance-level n-ary knowledge for robots."""

from linkkb.ontology import Distribution, Observation, Query, Schema, load_schema

__version__ = "0.1.0"
__all__ = ["Distribution", "Observation", "Query", "Schema", "load_schema", "__version__"]


def __getattr__(name: str):
    """Lazy exports, so ``import linkkb`` stays fast: ``linkkb.evaluate`` loads the harness on first use."""
    if name == "evaluate":
        from linkkb.reasoners.evaluation import evaluate

        return evaluate
    raise AttributeError(f"module 'linkkb' has no attribute {name!r}")
