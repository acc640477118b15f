"""The layers of docs/architecture.md hold, by a tool: import-linter's contract in ``pyproject.toml``, and
no import cycle between modules (imports inside functions included).

The folders map onto one import name (``kb/`` -> ``linkkb``, ``reasoners/`` -> ``linkkb.reasoners``
...), which an editable install resolves at import time; import-linter and grimp read packages from
disk, so the tests lay the package out as ``pip install .`` does, in a temporary folder, and check
that copy.
"""

from __future__ import annotations

import sys
from pathlib import Path

import grimp
import networkx as nx
import pytest

try:
    import tomllib
except ModuleNotFoundError:             # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
from lint_layers import layout, lint  # noqa: E402  (tools/: `make lint` runs the same)

PACKAGE_DIRS = {"linkkb": "kb", "linkkb/reasoners": "reasoners", "linkkb/adapters": "adapters",
                "linkkb/ontology": "ontology"}


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The package as installed: one ``linkkb`` tree of the project's Python files."""
    return layout(tmp_path_factory.mktemp("layout"))


def test_package_dirs_match_pyproject():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    mapping = config["tool"]["setuptools"]["package-dir"]
    assert {k.replace(".", "/"): v for k, v in mapping.items()} == PACKAGE_DIRS


def test_import_linter_contract_passes(installed):
    """``lint-imports`` exits 0: no import goes up a layer (the contract is in pyproject.toml)."""
    proc = lint(installed)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "1 kept, 0 broken" in proc.stdout, proc.stdout[-2000:]


def test_contract_covers_every_kb_module():
    """Each module of kb/ is named in the kb layer, so a new module cannot escape the contract."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    (contract,) = config["tool"]["importlinter"]["contracts"]
    named = {m.strip() for layer in contract["layers"] for m in layer.replace("|", ":").split(":")}
    modules = {p.stem for p in (ROOT / "kb").glob("*.py") if p.stem != "__init__"}
    modules |= {p.name for p in (ROOT / "kb").iterdir() if (p / "__init__.py").exists()}
    modules |= {"reasoners", "adapters", "ontology"}
    assert modules - named == set(), "add these modules of kb/ to a layer in pyproject.toml"
    assert named - modules == set(), "the contract names modules that do not exist"


def import_graph(installed: Path) -> nx.DiGraph:
    """Every import between the package's modules: inside functions and under ``TYPE_CHECKING`` too
    (a type-only import back into the facade is still a module that knows its caller)."""
    sys.path.insert(0, str(installed))
    try:
        g = grimp.build_graph("linkkb", cache_dir=None, exclude_type_checking_imports=False)
    finally:
        sys.path.remove(str(installed))
    out = nx.DiGraph()
    for m in g.modules:
        out.add_node(m)
        out.add_edges_from((m, i) for i in g.find_modules_directly_imported_by(m))
    return out


def test_no_import_cycles(installed, monkeypatch):
    """No cycle between modules, counting imports inside functions and type-only imports."""
    for name in [m for m in sys.modules if m == "linkkb" or m.startswith("linkkb.")]:
        monkeypatch.delitem(sys.modules, name)          # grimp must find the copy, not the editable install
    graph = import_graph(installed)
    assert graph.number_of_nodes() > 90                  # the whole package was read
    cycles = [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]
    assert cycles == [], cycles


def test_the_knowledge_base_offers_what_the_adapters_use():
    """The adapters type the KB as ``KnowledgeBaseAPI``; the KnowledgeBase satisfies it, with the
    Protocol's parameter names in its own signatures (a renamed keyword would break a caller)."""
    import inspect

    from linkkb import KnowledgeBase
    from linkkb.protocol import KnowledgeBaseAPI

    kb = KnowledgeBase("link")
    assert isinstance(kb, KnowledgeBaseAPI)
    for name, member in vars(KnowledgeBaseAPI).items():
        if callable(member) and not name.startswith("_"):
            wanted = list(inspect.signature(member).parameters)
            have = list(inspect.signature(getattr(KnowledgeBase, name)).parameters)
            assert have[:len(wanted)] == wanted, (name, have, wanted)
    kb.close()
