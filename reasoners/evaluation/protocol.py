"""The protocol's fixed parts: task names, the words every report states, seeds and tasks parsing."""

from __future__ import annotations

from typing import Sequence

from linkkb.ontology import DataFormatError
from linkkb.ontology.numbers import MAX_SEED, seed_arg

TASKS = ("missing-one", "known-k", "object-search")
QUERY_TASK = "queries"
KS = (1, 2, 3)

PROTOCOL_TEXT = {
    "filtered": ("filtered setting: a candidate other than the true value is removed if the completed "
                 "query is an observation of train, valid or test (known-k: a subset of one)"),
    "ties": "ties: realistic rank = mean of optimistic and pessimistic rank (PyKEEN)",
    "average": "metrics: micro-average over queries; mean ± sample std over seeds",
    "probabilities": ("NLL: mean -log p(true value) in nats (p floored at 1e-12), unfiltered; ECE: top-1 "
                      "expected calibration error, 10 equal-width confidence bins"),
}


def parse_seeds(text: str | int | Sequence[int]) -> list[int]:
    """``"0-4"`` -> [0..4]; ``"0,3,7-8"`` -> [0, 3, 7, 8]; ints pass through."""
    if isinstance(text, int):
        return [seed_arg(text)]
    if not isinstance(text, str):
        try:
            return [seed_arg(s, f"seed {s!r}") for s in text]
        except TypeError:
            raise DataFormatError(f"seeds must be a whole number, a text such as '0-4', or a list of "
                                  f"whole numbers, not {type(text).__name__} {text!r}"[:160]) from None
    seeds: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part[1:]:
                a, b = part.split("-", 1) if not part.startswith("-") else (part, "")
                seeds.extend(range(int(a), int(b) + 1))
            elif part:
                seeds.append(int(part))
    except ValueError:
        raise DataFormatError(f"cannot read seeds {text!r}: write e.g. 0-4 or 0,2,5") from None
    if not seeds:
        raise DataFormatError(f"no seeds in {text!r}")
    bad = [s for s in seeds if not 0 <= s <= MAX_SEED]
    if bad:
        raise DataFormatError(f"seeds must be whole numbers from 0 to {MAX_SEED}, not {bad[0]} (in {text!r}); "
                              "write e.g. 0-4 or 0,2,5")
    return list(dict.fromkeys(seeds))


def parse_tasks(task: str | Sequence[str]) -> list[str]:
    items = [t.strip() for t in task.split(",")] if isinstance(task, str) else list(task)
    if items == ["all"]:
        items = list(TASKS)
    for t in items:
        if t not in TASKS:
            raise DataFormatError(f"unknown task {t!r}; choose from {', '.join(TASKS)} or all")
    return list(dict.fromkeys(items))


