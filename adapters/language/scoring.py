"""Scoring the command parser against hand-written commands with their expected queries.

A test file is JSON Lines: ``{"command": ..., "known": {role: [values]}, "targets": [...],
"any_of": {...}, "negated": {...}, "asked": {role: value}, "unknown": [words]}`` (absent slots are
empty) or ``{"command": ..., "error": true}`` for a command that must be refused. Slots are compared
as sets (targets as an ordered list); a command is an exact match when every slot matches.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from .parser import CommandParser, LanguageError

SLOTS = ("targets", "known", "any_of", "negated", "asked", "unknown")


def _norm(slot: str, value) -> object:
    if slot == "targets":
        return list(value or [])
    if slot == "unknown":
        return sorted(value or [])
    if slot == "asked":
        return dict(value or {})
    return {r: sorted(v) for r, v in (value or {}).items() if v}


@dataclass
class Score:
    n: int = 0
    exact: int = 0
    slots: dict[str, int] = field(default_factory=lambda: {s: 0 for s in SLOTS})
    failures: list[tuple[str, dict, dict]] = field(default_factory=list)

    def table(self, label: str = "") -> list[tuple]:
        row = [label, self.n, f"{100 * self.exact / self.n:.1f}"]
        row += [f"{100 * self.slots[s] / self.n:.1f}" for s in SLOTS]
        return [tuple(row)]


def read_commands(path: str | Path) -> list[dict]:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def score(parser: CommandParser, commands: list[dict]) -> Score:
    s = Score()
    for c in commands:
        s.n += 1
        if c.get("error"):
            try:
                parser.parse(c["command"])
                ok = False
            except LanguageError:
                ok = True
            s.exact += ok
            for slot in SLOTS:
                s.slots[slot] += ok
            if not ok:
                s.failures.append((c["command"], {"error": True}, {"error": False}))
            continue
        try:
            got = parser.parse(c["command"]).as_dict()
        except LanguageError as e:
            got = {"error": str(e)}
        ok_all = True
        for slot in SLOTS:
            ok = _norm(slot, got.get(slot)) == _norm(slot, c.get(slot))
            s.slots[slot] += ok
            ok_all &= ok
        s.exact += ok_all
        if not ok_all:
            s.failures.append((c["command"], {k: c.get(k) for k in SLOTS if c.get(k)}, got))
    return s
