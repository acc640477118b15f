"""The evaluation harness: the paper's tasks, metrics over seeds, results as data, JSON and tables.

Protocol (docs/evaluation.md has the full text):

- **missing-one**: every pair of every test observation hidden in turn; all values of its role are
  ranked (values of a multi-valued target role that are still known are not candidates).
- **known-k** (k = 1..K, K capped by the longest test observation): k known pairs plus one hidden
  target sampled from a test observation; a sample is kept only if its k known pairs are not a subset
  of any train or validation observation (novel relations). Seeded; a fixed number per k.
- **object-search**: every test observation with one value of each of the schema's two search
  roles (a household's room and location; ``search_roles`` to choose others); knowns are its other
  pairs; all (a, b) pairs are ranked, by the product of marginals p(a|k) p(b|k) and, for reasoners
  with ``exact_joint``, also by the chain rule p(a|k) p(b|a,k).
- **queries**: a fixed query file evaluated exactly as written.

Filtered setting: a candidate other than the true value is removed when it also answers the query in
the data (missing-one: known + candidate is an observation of train, valid or test; known-k: known +
candidate is a subset of one). Ties use the realistic rank (mean of the optimistic and pessimistic
rank, as PyKEEN). MRR and Hits@1/2/3 are micro-averages over queries; seeds give mean and sample std.

Every reasoner is run on its own: one that is not applicable to the data (``applies_to``), unknown, or
whose fit/predict raises is reported with its reason, and the others are still scored.

The package, along its seams (each module needs only those before it):

- ``protocol``: task names, the protocol's words, seeds and tasks parsing;
- ``config``: ``EvalConfig``, every option of one evaluation;
- ``results``: results as data (``EvaluationResults`` and below) and their JSON;
- ``queries``: the splits of a seed and the queries every reasoner of that seed answers (missing-one,
  known-k, object search, query files);
- ``scoring``: a reasoner's answers -> ranks, NLL, calibration (and object-search ranks);
- ``run``: ``evaluate``, training and scoring every reasoner on every seed, isolated;
- ``tables``: the text tables;
- ``families``: running and summarising a family of generated worlds (``benchmarks/worlds.py``).

It sees only ``Dataset`` objects: reading data files (JSONL, LINK pickles, RDF) is the KB layer's
(``linkkb.evaluate`` in ``kb/harness.py``).
"""

from .config import EvalConfig
from .protocol import KS, PROTOCOL_TEXT, QUERY_TASK, TASKS, parse_seeds, parse_tasks
from .queries import (RankQueries, SearchQueries, Splits, known_k_queries, make_splits, missing_one_queries,
                      object_search_queries, read_query_file, write_query_file)
from .results import FORMAT_VERSION, EvaluationResults, ReasonerResult, SeedRun, TaskScore, mean_std
from .run import evaluate
from .scoring import attention_matrix, predict_checked, score_ranking, score_search

__all__ = ["FORMAT_VERSION", "KS", "PROTOCOL_TEXT", "QUERY_TASK", "TASKS", "EvalConfig", "EvaluationResults", "RankQueries",
           "ReasonerResult", "SearchQueries", "SeedRun", "Splits", "TaskScore", "attention_matrix", "evaluate",
           "known_k_queries", "make_splits", "mean_std", "missing_one_queries", "object_search_queries",
           "parse_seeds", "parse_tasks", "predict_checked", "read_query_file", "score_ranking", "score_search",
           "write_query_file"]
