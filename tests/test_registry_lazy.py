"""Lazy reasoner loading: a declared reasoner's module is imported when it is first used."""

from __future__ import annotations

import subprocess
import sys

import pytest

from linkkb.ontology import ReasonerError
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.registry import LazyReasoner, Registry


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
                         capture_output=True, text=True, timeout=120, check=True)
    return set(out.stdout.split())


@pytest.mark.parametrize("name", ["cooccur", "prior", "bayes", "lca"])
def test_counting_reasoners_never_import_torch(name):
    mods = _modules_after("from linkkb.reasoners import create\nfrom linkkb.ontology import load_schema\n"
                          f"create({name!r}, load_schema('link'))")
    assert "torch" not in mods
    assert "linkkb.reasoners.link_ar" not in mods and "linkkb.reasoners.tucker" not in mods


def test_a_torch_reasoner_imports_only_its_module():
    mods = _modules_after("from linkkb.reasoners import get_reasoner\nget_reasoner('link-ar')")
    assert "linkkb.reasoners.link_ar" in mods and "linkkb.reasoners.link_ae" not in mods


def test_names_import_nothing_and_a_failing_declaration_is_reported():
    reg = Registry()
    reg.register(type("plugin", (), {"linkkb_reasoners": staticmethod(hookimpl(lambda: [
        LazyReasoner("tp-missing", "a_module_that_is_not_there:Cls", "declared, cannot import"),
        LazyReasoner("tp-misnamed", "linkkb.reasoners.simple:Prior", "declared under the wrong name")]))})(),
        name="lazy-test")
    assert {"tp-missing", "tp-misnamed", "cooccur", "link-ar"} <= set(reg.names())
    with pytest.raises(ReasonerError, match="'tp-missing' cannot be loaded: ModuleNotFoundError"):
        reg.get("tp-missing")
    with pytest.raises(ReasonerError, match="named 'prior', but was declared as 'tp-misnamed'"):
        reg.get("tp-misnamed")
    assert reg.get("cooccur").name == "cooccur"                      # the others still work
    broken = {b.name for b in reg.broken()}
    assert {"local:tp-missing", "local:tp-misnamed"} <= broken
    assert "tp-missing" not in {i.name for i in reg.infos()}
