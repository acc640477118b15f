"""``linkkb.evaluate``: the evaluation harness over data FILES (the KB layer reads them).

The harness itself (``linkkb.reasoners.evaluation``) lives in the reasoner layer and sees only
``Dataset`` objects. This module reads data files of every format the KB reads (JSONL, LINK pickles,
Turtle, N-Quads, ... via ``linkkb.io.sources.read_file``) under a schema choice, makes them Datasets
(or fixed train / valid / test splits) and hands them on. A LINK pickle's keys that the schema names
are read as roles too (``kb/io/link_pickle.py``).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

from linkkb.ontology import DataFormatError, Dataset, Observation, Schema, load_schema
from linkkb.ontology.canonical import canonicalise_all, schema_for
from linkkb.reasoners.evaluation import EvalConfig, EvaluationResults
from linkkb.reasoners.evaluation import evaluate as evaluate_datasets

from linkkb.io.sources import read_file

Report = Callable[[str], None]


def evaluate(config: "EvalConfig | Any" = None, /, **options: Any) -> EvaluationResults:
    """Train every reasoner on every seed and score it; the options are those of
    :class:`linkkb.reasoners.evaluation.EvalConfig` (``config`` and/or keywords, as
    ``linkkb.reasoners.evaluation.evaluate``). Here ``data`` and ``train`` / ``valid`` / ``test`` may
    also be data files (a path or a list of paths), which are read before the run."""
    cfg = EvalConfig.make(config, options)
    if cfg.fixed_split:
        if cfg.data is not None:
            raise DataFormatError("give either data (split by seed) or train/valid/test splits, not both")
        cfg = cfg.with_data(None, *load_split_files(cfg.train, cfg.valid, cfg.test, cfg.schema, cfg.report))
    elif cfg.data is not None and not isinstance(cfg.data, Dataset):
        cfg = cfg.with_data(load_data(cfg.data, cfg.schema, cfg.report), None, None, None)
    return evaluate_datasets(cfg)


def _paths(spec: Any) -> list[str | Path]:
    return [spec] if isinstance(spec, (str, Path)) else list(spec)


def _reader(schema: "str | Path | Schema") -> Callable[[str | Path], list[Observation]]:
    known = None if isinstance(schema, (str, Path)) and str(schema) == "infer" else load_schema(schema)
    return lambda path: read_file(path, known)


def load_data(data: Any, schema: "str | Path | Schema" = "link", report: Report | None = None) -> Dataset:
    """One Dataset of data files (named by their stems), under a schema choice (``infer``: from them)."""
    paths = _paths(data)
    read = _reader(schema)
    observations = [o for p in paths for o in read(p)]
    sch, observations = schema_for(schema, observations, report)
    return Dataset.from_observations(sch, observations, name=",".join(Path(p).stem for p in paths))


def load_split_files(train: Any, valid: Any, test: Any, schema: "str | Path | Schema" = "link",
                     report: Report | None = None) -> tuple[Dataset | None, Dataset | None, Dataset | None]:
    """Train / valid / test Datasets of split files under one schema (``infer`` reads all files), or
    the Datasets as given. An observation without an object id is its own object, named per split so
    ids never collide; the harness then refuses an object in two splits (naming it)."""
    given = {"train": train, "valid": valid, "test": test}
    if all(isinstance(v, Dataset) or v is None for v in given.values()):
        return train, valid, test
    if any(isinstance(v, Dataset) for v in given.values()):
        raise DataFormatError("give the train, valid and test splits all as files or all as Datasets")
    if train is None or test is None:
        raise DataFormatError("give both a train and a test split (valid is optional)")
    read = _reader(schema)
    obs = {}
    for k, v in given.items():
        rows = [o for p in _paths(v) for o in read(p)] if v is not None else []
        obs[k] = [o if o.object_id is not None else replace(o, object_id=f"{k}-row{i}") for i, o in enumerate(rows)]
    sch, _ = schema_for(schema, [o for part in obs.values() for o in part], report)   # infer over all files
    name = Path(_paths(train)[0]).stem
    parts = {k: Dataset.from_observations(sch, canonicalise_all(sch, v), name=name) if given[k] is not None
             else None for k, v in obs.items()}
    return parts["train"], parts["valid"], parts["test"]
