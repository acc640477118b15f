"""The shared part of ``make report`` (``benchmarks/report.py``): where the documents and the recorded
runs are, the registry of sections, and the readers of what the benchmarks wrote."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
IMG = ROOT / "docs" / "img"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
MARKER = re.compile(r"(<!-- report:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- /report:(?P=name) -->)", re.S)

SECTIONS: dict[str, Callable[[Path], str]] = {}


def section(name: str) -> Callable[[Callable[[Path], str]], Callable[[Path], str]]:
    """Register a function of the results folder as the writer of the block ``name``."""
    def register(fn: Callable[[Path], str]) -> Callable[[Path], str]:
        SECTIONS[name] = fn
        return fn
    return register


# ---- reading what the benchmarks wrote -------------------------------------------------------------

def text_tables(path: Path) -> dict[str, list[dict[str, str]]]:
    """The tables a command printed (``linkkb.ontology.text.table``: a header, a line of dashes, rows),
    by the line above each table (its title; "" for none), each row a dict by column name."""
    lines = path.read_text().splitlines()
    out: dict[str, list[dict[str, str]]] = {}
    for i, line in enumerate(lines):
        if i == 0 or not re.fullmatch(r"-+( +-+)*", line):
            continue
        starts = [m.start() for m in re.finditer(r"-+", line)]
        def cells(text: str) -> list[str]:
            return [text[a:b].strip() for a, b in zip(starts, starts[1:] + [len(text) + 1])]
        header = cells(lines[i - 1])
        top = i - 1                                 # the title: the first line of the paragraph above
        while top > 0 and lines[top - 1].strip():
            top -= 1
        title = lines[top].strip() if top < i - 1 else ""
        rows = []
        for row in lines[i + 1:]:
            if not row.strip():
                break
            rows.append(dict(zip(header, cells(row))))
        out.setdefault(title, rows)
    return out


def table_starting(path: Path, prefix: str) -> list[dict[str, str]]:
    """The first table of ``path`` whose title starts with ``prefix``."""
    for title, rows in text_tables(path).items():
        if title.startswith(prefix):
            return rows
    raise KeyError(f"{path.name}: no table titled {prefix!r}...")


def first_table(path: Path) -> list[dict[str, str]]:
    """The first table of ``path``."""
    return next(iter(text_tables(path).values()))


def row(rows: list[dict[str, str]], **match: str) -> dict[str, str]:
    """The row whose cells equal ``match``."""
    for r in rows:
        if all(r.get(k) == v for k, v in match.items()):
            return r
    raise KeyError(f"no row {match}")


def mean(cell: str) -> float:
    """The mean of a ``mean ± std`` cell."""
    return float(cell.split("±")[0])


def markdown(header: list[str], rows: list[list[object]]) -> str:
    """A Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def secs(cell: str) -> str:
    """A training time as the tables print it, rounded for reading."""
    x = float(cell)
    return "0" if x < 0.05 else f"{x:.0f}" if x >= 10 else f"{x:.1f}" if x >= 1 else f"{x:.2f}"
