"""``linkkb.evaluate``: the evaluation harness with the KB's file readers.

The harness itself (``linkkb.reasoners.evaluation``) lives in the reasoner layer and reads only
JSONL; this wrapper hands it ``linkkb.sources.read_file`` so that LINK pickles and RDF files work too
(a pickle's keys that the schema names are read as roles, see ``kb/link_pickle.py``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from linkkb.ontology import load_schema
from linkkb.reasoners.evaluation import EvaluationResults
from linkkb.reasoners.evaluation import evaluate as _evaluate

from .sources import read_file


def evaluate(*args: Any, **kwargs: Any) -> EvaluationResults:
    """Train every reasoner on every seed and score it; see ``linkkb.reasoners.evaluation.evaluate``.
    Data files may be JSONL, LINK pickles or RDF."""
    if "read" not in kwargs:
        spec = kwargs.get("schema", "link")
        known = None if isinstance(spec, (str, Path)) and str(spec) == "infer" else load_schema(spec)
        kwargs["read"] = lambda path: read_file(path, known)
    return _evaluate(*args, **kwargs)
