"""Two kinds of reasoner, each with its own hook: static reasoners (``linkkb_reasoners``: fit on a data
set, predict a QueryBatch) and temporal ones (``linkkb_temporal_reasoners``: fit on and answer from
object histories). Neither kind carries methods that only raise; asking for one where the other is
needed is one clear line. Entry points are loaded by pluggy, one name at a time, and a clash of entry
point names between two distributions is reported, not silently dropped."""

from __future__ import annotations

import sys
import textwrap

import pytest

from linkkb.ontology import ReasonerError, Role, Schema
from linkkb.reasoners.base import Model, Reasoner
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.registry import Registry
from linkkb.reasoners.temporal import Persistence, TemporalReasoner

registry_module = sys.modules["linkkb.reasoners.registry"]
SCHEMA = Schema([Role("class", ("cup", "fork")), Role("room", ("kitchen", "garage"))], name="kinds")


class Stay(TemporalReasoner):
    name = "kinds-stay"
    description = "a temporal test reasoner"


def test_the_builtin_temporal_reasoner_is_its_own_kind():
    infos = {i.name: i for i in Registry().infos()}
    assert infos["persistence"].kind == "temporal" and infos["cooccur"].kind == "static"
    assert issubclass(Persistence, Model) and not issubclass(Persistence, Reasoner)
    assert not hasattr(Persistence, "fit") and not hasattr(Persistence, "predict")
    assert hasattr(Persistence, "fit_transitions") and hasattr(Persistence, "predict_transitions")


def test_a_temporal_reasoner_where_a_static_one_is_needed_is_one_line(monkeypatch):
    from linkkb.knowledge_base import KnowledgeBase

    monkeypatch.setattr(registry_module, "_REGISTRY", Registry())
    with pytest.raises(ReasonerError, match="'persistence' is a temporal reasoner, not a static one: it learns "
                                            "from the KB's time-stamped object histories"):
        registry_module.get_reasoner("persistence", kind="static")
    kb = KnowledgeBase(SCHEMA)
    kb.observe([{"class": "cup", "room": "kitchen"}, {"class": "fork", "room": "garage"}])
    with pytest.raises(ReasonerError, match="'persistence' is a temporal reasoner"):
        kb.train("persistence")
    assert registry_module.get_reasoner("persistence") is Persistence        # any kind: object memory's lookup


def test_each_hook_contributes_its_own_kind_and_a_class_from_the_wrong_hook_is_refused():
    class Plugin:
        @hookimpl
        def linkkb_temporal_reasoners(self):
            return [Stay]

    class Wrong:
        @hookimpl
        def linkkb_reasoners(self):
            return [type("Late", (Stay,), {"name": "kinds-late"})]

    reg = Registry()
    reg.register(Plugin(), name="tests:kinds")
    reg.register(Wrong(), name="tests:wrong")
    assert reg.get("kinds-stay", kind="temporal") is Stay
    assert "kinds-late" not in reg.names()
    broken = {b.name: b.error for b in reg.broken()}
    assert "is a temporal reasoner; return it from the hook linkkb_temporal_reasoners" in broken["tests:wrong:kinds-late"]


def _dist(root, dist: str, module: str, source: str, ep_name: str) -> None:
    (root / f"{module}.py").write_text(textwrap.dedent(source))
    info = root / f"{dist.replace('-', '_')}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[linkkb.reasoners]\n{ep_name} = {module}\n")


PLUGIN = '''
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.simple import Prior

class P(Prior):
    name = "{name}"
    description = "test"

@hookimpl
def linkkb_reasoners():
    return [P]
'''


def test_entry_points_load_through_pluggy_and_a_name_clash_is_reported(tmp_path, monkeypatch):
    root = tmp_path / "site"
    root.mkdir()
    _dist(root, "kinds-one", "kinds_one", PLUGIN.format(name="kinds-one"), "plugin")
    _dist(root, "kinds-two", "kinds_two", PLUGIN.format(name="kinds-two"), "plugin")
    monkeypatch.syspath_prepend(str(root))
    try:
        reg = Registry()
        names = reg.names()
        loaded = {getattr(d, "project_name", None) for _, d in reg.pm.list_plugin_distinfo()}
        assert loaded & {"kinds-one", "kinds-two"} and len(loaded & {"kinds-one", "kinds-two"}) == 1
        winner = (loaded & {"kinds-one", "kinds-two"}).pop()
        loser = ({"kinds-one", "kinds-two"} - {winner}).pop()
        assert winner in names and loser not in names
        clash = {b.name: b.error for b in reg.broken()}[f"{loser}:plugin"]
        assert clash == f"its entry point name 'plugin' is taken by {winner}; give the entry point another name"
    finally:
        for m in ("kinds_one", "kinds_two"):
            sys.modules.pop(m, None)


@pytest.mark.parametrize("module", ["torch_base", "wrappers", "experts", "training", "torch_util"])
def test_the_torch_base_depends_on_no_concrete_reasoner(module):
    """The shared machinery (training loop, experts mixed in) finds concrete reasoners by name
    through the registry; it imports none of their modules."""
    import ast
    from pathlib import Path

    from linkkb.reasoners.cards import STATIC, TEMPORAL

    concrete = {c.target.partition(":")[0].rsplit(".", 1)[-1] for c in [*STATIC, *TEMPORAL]}
    source = (Path(__file__).resolve().parents[1] / "reasoners" / f"{module}.py").read_text()
    ours = ("linkkb.reasoners.",)                 # modules of this package, not e.g. tqdm.auto

    def own(name: str | None, level: int) -> bool:
        return level > 0 or (name or "").startswith(ours)

    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and own(node.module, node.level):
            imported |= {node.module.rsplit(".", 1)[-1]} if node.module else set()
            imported |= {a.name for a in node.names} if not node.module else set()
        elif isinstance(node, ast.Import):
            imported |= {a.name.rsplit(".", 1)[-1] for a in node.names if own(a.name, 0)}
    assert imported & concrete == set(), f"{module} imports {sorted(imported & concrete)}"
