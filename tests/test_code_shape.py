"""The shape of the product code, read from its syntax trees: no module uses another module's
private names, no file is over 500 lines and no function over 80.

A private name is one with a leading underscore (dunders aside). Inside a module, ``self._x`` and
``cls._x`` are the object's own business; ``other._x`` or ``from m import _x`` reach into another
module and make its internals a contract nobody declared. A module that needs such a thing gets a
public name for it instead.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PRODUCT = ("kb", "reasoners", "adapters", "ontology")
MAX_FILE_LINES = 500
MAX_FUNCTION_LINES = 80

# Files that are being split elsewhere; each is named with why, and leaves this list when it is done.
EXEMPT: dict[str, str] = {}

# Third-party names with a leading underscore that have no public spelling, (module or object, name):
# os._exit is the documented way to leave without running atexit handlers; torch's multi-tensor
# ``_foreach_*`` ops are the one-kernel form of a Python loop over tensors (the EMA of the weights);
# ``Tensor._version`` is torch's in-place version counter, the only cheap sign that weights changed.
# (None: on any object, a tensor here).
ALLOWED = {("os", "_exit"), ("torch", "_foreach_lerp_"), ("torch", "_foreach_copy_"), (None, "_version")}


def product_files() -> list[Path]:
    return sorted(p for d in PRODUCT for p in (ROOT / d).rglob("*.py") if "__pycache__" not in p.parts)


def rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_uses(tree: ast.AST) -> list[tuple[int, str]]:
    """``(line, what)`` for each use of another object's or module's private name."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and is_private(node.attr):
            owner = node.value.id if isinstance(node.value, ast.Name) else None
            if owner in ("self", "cls") or {(owner, node.attr), (None, node.attr)} & ALLOWED:
                continue
            out.append((node.lineno, f"{ast.unparse(node.value)}.{node.attr}"))
        elif isinstance(node, ast.ImportFrom):
            out.extend((node.lineno, f"from {node.module} import {a.name}") for a in node.names if is_private(a.name))
    return out


def long_functions(tree: ast.AST) -> list[tuple[int, str, int]]:
    """``(line, name, length)`` for each function or method longer than the limit (decorators excluded)."""
    return [(n.lineno, n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > MAX_FUNCTION_LINES]


def test_private_use_finder_sees_what_it_should():
    tree = ast.parse("from m import _x\nkb._answer(1)\nself._ok()\ncls._ok\nos._exit(0)\nx.__len__()\n")
    assert [what for _, what in private_uses(tree)] == ["from m import _x", "kb._answer"]


def test_no_module_uses_another_modules_private_names():
    bad = [f"{rel(p)}:{line} {what}" for p in product_files() if rel(p) not in EXEMPT
           for line, what in private_uses(ast.parse(p.read_text()))]
    assert bad == [], "give these a public name:\n" + "\n".join(bad)


def test_no_product_file_is_over_500_lines():
    bad = [f"{rel(p)}: {n} lines" for p in product_files() if rel(p) not in EXEMPT
           for n in [len(p.read_text().splitlines())] if n > MAX_FILE_LINES]
    assert bad == []


def test_no_product_function_is_over_80_lines():
    bad = [f"{rel(p)}:{line} {name}: {n} lines" for p in product_files() if rel(p) not in EXEMPT
           for line, name, n in long_functions(ast.parse(p.read_text()))]
    assert bad == []


def test_exemptions_name_existing_files():
    assert all((ROOT / f).exists() for f in EXEMPT)
