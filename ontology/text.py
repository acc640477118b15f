"""Plain text tables for the CLI, the evaluation reports and the benchmarks."""

from __future__ import annotations

from typing import Sequence


def table(rows: Sequence[Sequence[object]], header: Sequence[str], floatfmt: str = ".3f") -> str:
    """A plain aligned text table (numbers right-aligned)."""
    def fmt(x: object) -> str:
        return format(x, floatfmt) if isinstance(x, float) else str(x)

    cells = [[fmt(x) for x in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(header)]
    numeric = [all(isinstance(r[i], (int, float)) for r in rows) and rows for i in range(len(header))]
    def line(r: Sequence[str]) -> str:
        return "  ".join(c.rjust(w) if n else c.ljust(w) for c, w, n in zip(r, widths, numeric)).rstrip()
    out = [line(list(header)), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in cells]
    return "\n".join(out)
