"""A tiny tool world for the KB-folder tests: the place follows the tool, two observations of each
object, imported into a KB folder with the CLI (schema inferred)."""

from __future__ import annotations

from pathlib import Path

from linkkb.app.cli import main
from linkkb.ontology import Observation, write_jsonl

PLACE = {"drill": "dock", "hammer": "pegboard", "saw": "pegboard", "wrench": "toolbox"}


def tools(n_objects: int = 30, prefix: str = "", instance_prefix: str | None = None,
          states: bool = True) -> list[Observation]:
    """Two observations of each of ``n_objects`` tools; ``states`` adds a 'state' role (every third
    observation worn)."""
    out = []
    for i in range(2 * n_objects):
        tool = list(PLACE)[(i // 2) % 4]
        values = {"tool": tool, "state": "ok" if i % 3 else "worn", "place": PLACE[tool]}
        if not states:
            del values["state"]
        out.append(Observation.make(values, object_id=f"{prefix}{i // 2}",
                                    instance_id=f"{prefix if instance_prefix is None else instance_prefix}{i}"))
    return out


def import_tools(tmp_path: Path, observations: list[Observation]) -> Path:
    """A KB folder ``tmp_path/kb`` holding the observations, imported with ``linkkb import``."""
    write_jsonl(tmp_path / "tools.jsonl", observations)
    assert main(["import", str(tmp_path / "tools.jsonl"), "--kb", str(tmp_path / "kb"), "--schema", "infer"]) == 0
    return tmp_path / "kb"
