"""Pacing an evaluation: a line per finished run, what the rest would cost, and a time budget.

An evaluation is ``reasoners x seeds`` runs (each: fit, then answer every task). After each run the
harness knows how long that reasoner takes here, so it can say what the remaining runs would cost
(the mean of each reasoner's finished runs; a reasoner not run yet is "unknown" until its first run)
and, under a budget, not start a run that would take the evaluation past it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field


@dataclass
class Pacing:
    """Runs planned and finished, seconds per reasoner, and the budget (None: none)."""

    planned: int
    budget_s: float | None = None
    start: float = field(default_factory=time.perf_counter)
    seconds: dict[str, list[float]] = field(default_factory=dict)
    done: int = 0
    #: why the evaluation ended before every planned run: "interrupted", "budget", or None
    stopped: str | None = None

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def estimate(self, name: str) -> float | None:
        """Seconds one more run of ``name`` would take (mean of its finished runs), None if unknown."""
        done = self.seconds.get(name)
        return sum(done) / len(done) if done else None

    def cost(self, todo: list[str]) -> tuple[float, int]:
        """(estimated seconds of the runs ``todo`` names, how many of them cannot be estimated yet)."""
        known = [self.estimate(n) for n in todo]
        return sum(s for s in known if s is not None), sum(s is None for s in known)

    def finished(self, name: str, seconds: float) -> None:
        self.seconds.setdefault(name, []).append(seconds)
        self.done += 1

    def fits(self, name: str) -> bool:
        """Whether a run of ``name`` fits in what is left of the budget (always without one; a
        reasoner with no finished run yet is started while any budget is left)."""
        if self.budget_s is None:
            return True
        left = self.budget_s - self.elapsed()
        guess = self.estimate(name)
        return left > 0 and (guess is None or guess <= left)

    def cost_text(self, todo: list[str]) -> str:
        seconds, unknown = self.cost(todo)
        if not todo:
            return "nothing left"
        text = f"the other {len(todo)} run{'s' if len(todo) != 1 else ''} would take about {_duration(seconds)}"
        return text + (f" plus {unknown} not yet timed" if unknown else "")

    def run_line(self, name: str, seed: int, seconds: float, mrr: float | None, todo: list[str]) -> str:
        """``[3/20] link-ae seed 0: 84 s, missing-one MRR 0.612; the other 17 runs would take about 12 min``"""
        score = f", MRR {mrr:.3f}" if mrr is not None else ""
        return f"[{self.done}/{self.planned}] {name} seed {seed}: {seconds:.0f} s{score}; {self.cost_text(todo)}"

    def stop_line(self, todo: list[str]) -> str:
        """Why the evaluation ended early and what the rest would have cost."""
        why = ("interrupted" if self.stopped == "interrupted" else
               f"stopped at the budget of {_duration(self.budget_s or 0.0)}")
        return (f"{why} after {self.done} of {self.planned} runs ({_duration(self.elapsed())}); "
                f"{self.cost_text(todo)}")


def _duration(seconds: float) -> str:
    if seconds < 10:
        return f"{seconds:.1f} s"
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"
