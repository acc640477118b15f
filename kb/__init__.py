"""linkkb: a probabilistic knowledge base of instance-level n-ary knowledge for robots."""

__version__ = "0.1.0"
__all__ = ["Distribution", "KnowledgeBase", "Observation", "Query", "Schema", "load_schema", "__version__"]


def __getattr__(name: str):
    """Lazy exports: ``linkkb.KnowledgeBase`` imports the KB (and its store) only when first used,
    the data types (and numpy) likewise, so ``import linkkb`` costs nothing until they are."""
    if name in ("Distribution", "Observation", "Query", "Schema", "load_schema"):
        import linkkb.ontology

        return getattr(linkkb.ontology, name)
    if name == "KnowledgeBase":
        from linkkb.knowledge_base import KnowledgeBase

        return KnowledgeBase
    if name == "evaluate":          # the evaluation harness, with the KB's file readers
        from linkkb.harness import evaluate

        return evaluate
    if name == "EvalConfig":        # evaluate's options as one object
        from linkkb.reasoners.evaluation import EvalConfig

        return EvalConfig
    raise AttributeError(f"module 'linkkb' has no attribute {name!r}")
