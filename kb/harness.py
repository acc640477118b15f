"""``linkkb.evaluate``: the evaluation harness with the KB's file readers.

The harness itself (``linkkb.reasoners.evaluation``) lives in the reasoner layer and reads only
JSONL; this wrapper hands it ``linkkb.sources.read_file`` so that LINK pickles and RDF files work too.
"""

from __future__ import annotations

from typing import Any

from linkkb.reasoners.evaluation import EvaluationResults
from linkkb.reasoners.evaluation import evaluate as _evaluate

from .sources import read_file


def evaluate(*args: Any, **kwargs: Any) -> EvaluationResults:
    """Train every reasoner on every seed and score it; see ``linkkb.reasoners.evaluation.evaluate``.
    Data files may be JSONL, LINK pickles or RDF."""
    kwargs.setdefault("read", read_file)
    return _evaluate(*args, **kwargs)


