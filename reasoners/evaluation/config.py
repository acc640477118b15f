"""What one evaluation runs: the reasoners, tasks, seeds, data and options of ``evaluate``, as one
object that a caller builds once, passes on, and prints in a report."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from linkkb.ontology import Dataset, Schema

Report = Callable[[str], None]


@dataclass
class EvalConfig:
    """Options of :func:`linkkb.reasoners.evaluation.evaluate`.

    reasoners: registered names (a list or "a,b,c") and/or ``Reasoner`` classes.
    data: None (the built-in household world, under ``schema``) or a ``Dataset``, split by object with
    each seed; or ``train``/``test`` (and ``valid``) Datasets: the split is then fixed and the seed
    only seeds training and sampling (``linkkb.evaluate``, the KB layer, also takes data FILES here).
    queries: a query file evaluated instead of generated queries (task "queries").
    configs: reasoner name -> config overrides. attention: also aggregate ``attention()`` of the
    reasoners that offer it (LINK-AE, Fig. 5). save_queries: write each seed's generated ranking
    queries as query files (``PATH.seed<N>.<task>.jsonl``). threads: torch intra-op threads for every
    reasoner (1 is often fastest on a shared machine). on_run(name, seed): called after each
    reasoner's run of a seed (a caller's progress bar). on_result(results): called after each run
    with the results so far (a caller writes them, so an interrupted evaluation keeps what finished).
    budget_s: seconds the evaluation may take; a run that would go past it (by its reasoner's
    finished runs) is not started, and the results say what the rest would have cost.
    """

    reasoners: "str | Sequence[Any]" = ("prior", "cooccur")
    task: "str | Sequence[str]" = "missing-one"
    seeds: "str | int | Sequence[int]" = (0,)
    data: Any = None
    schema: "str | Path | Schema" = "link"
    queries: "str | Path | None" = None
    train: Any = None
    valid: Any = None
    test: Any = None
    k_max: int = 17
    samples_per_k: int = 500
    search_roles: tuple[str, str] | None = None          # None: the schema's search targets
    configs: dict[str, dict[str, Any]] | None = None
    fractions: tuple[float, float, float] = (0.7, 0.15, 0.15)
    attention: bool = False
    batch_size: int = 8192
    progress: bool = False
    fit_progress: bool = False
    save_queries: "str | Path | None" = None
    threads: int | None = None
    report: Report | None = None
    on_run: Callable[[str, int], None] | None = None
    on_result: "Callable[[Any], None] | None" = None
    budget_s: float | None = None

    @classmethod
    def make(cls, config: "EvalConfig | str | Sequence[Any] | None", options: Mapping[str, Any]) -> "EvalConfig":
        """``config`` with ``options`` replacing fields; a ``config`` that is not an EvalConfig names
        the reasoners (``evaluate(["prior", "bayes"], seeds=[0, 1])``)."""
        known = {f.name for f in fields(cls)}
        stray = sorted(set(options) - known)
        if stray:
            raise TypeError(f"evaluate() has no option {', '.join(map(repr, stray))}; "
                                f"the options are {', '.join(sorted(known))}")
        if isinstance(config, EvalConfig):
            return replace(config, **options)
        if config is not None:
            if "reasoners" in options:
                raise TypeError("evaluate() got the reasoners twice (first argument and reasoners=)")
            options = {**options, "reasoners": config}
        return cls(**options)

    @property
    def fixed_split(self) -> bool:
        """Whether train/test splits are given (the seed then does not split)."""
        return self.train is not None or self.test is not None

    def with_data(self, data: Dataset | None, train: Dataset | None, valid: Dataset | None,
                  test: Dataset | None) -> "EvalConfig":
        """The same evaluation over Datasets read from the files this config named."""
        return replace(self, data=data, train=train, valid=valid, test=test)
