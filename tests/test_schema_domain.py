"""The schema declares its domain (ontology/domain.py): place roles, search targets, infer roles, role
priority and question phrases come from the schema file, and the generic code names no household role."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from linkkb.ontology import Domain, Schema, SchemaError, load_schema

ROOT = Path(__file__).resolve().parents[1]
WORKSHOP = Path(__file__).parent / "data" / "workshop.ttl"

#: Modules that are about the household by design, each with its reason.
HOUSEHOLD_MODULES = {
    "kb/io/link_pickle.py": "reads the public LINK data set's pickle, whose fields are household roles",
    "kb/app/commands/demo.py": "the demo runs household queries on the shipped household data",
}


def string_constants(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every string constant of a module that is not a docstring."""
    tree = ast.parse(path.read_text())
    docs = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body \
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            docs.add(id(body[0].value))
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def generic_modules() -> list[Path]:
    out = []
    for folder in ("kb", "reasoners", "adapters"):
        out += [p for p in sorted((ROOT / folder).rglob("*.py"))
                if p.relative_to(ROOT).as_posix() not in HOUSEHOLD_MODULES]
    return out


def test_generic_code_names_no_place_role_of_the_household():
    places = set(load_schema("link").domain.place_roles)
    assert places == {"room", "location"}
    hits = [f"{p.relative_to(ROOT)}:{line}: {text!r}" for p in generic_modules()
            for line, text in string_constants(p) if text in places]
    assert not hits, "household place roles named in generic code:\n" + "\n".join(hits)


def test_the_language_adapter_names_no_household_role_but_class():
    roles = set(load_schema("link").role_names) - {"class"}
    hits = [f"{p.relative_to(ROOT)}:{line}: {text!r}" for p in sorted((ROOT / "adapters/language").glob("*.py"))
            for line, text in string_constants(p) if text in roles]
    assert not hits, "\n".join(hits)


def test_the_scan_sees_a_role_name_in_code(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('"""room"""\nX = ("room", "location")\n')
    assert string_constants(f) == [(2, "room"), (2, "location")]


def test_the_household_schema_declares_its_domain():
    d = load_schema("link").domain
    assert d.place_roles == ("room", "location") and d.place == "location"
    assert d.container("location") == "room" and d.container("room") is None and d.container("color") is None
    assert d.search_targets == d.infer_roles == ("room", "location")
    assert d.role_priority[:3] == ("class", "material", "color") and len(d.role_priority) == 16
    assert ("how heavy", "weight") in d.questions and ("which room", "room") in d.questions


def test_a_schema_without_annotations_has_no_places_and_its_own_role_order():
    ws = Schema.from_turtle(WORKSHOP)
    assert ws.domain.place_roles == ws.domain.search_targets == ws.domain.infer_roles == ()
    assert ws.domain.role_priority == ws.role_names
    with pytest.raises(SchemaError, match="no place roles"):
        ws.domain.place


def test_the_domain_survives_json_and_old_json_gets_the_builtin_one():
    link = load_schema("link")
    data = link.to_dict()
    assert Schema.from_dict(data).domain == link.domain
    data.pop("domain")                      # a KB folder written before schemas declared domains
    assert Schema.from_dict(data).domain == link.domain
    ws = Schema.from_turtle(WORKSHOP)
    again = Schema.from_dict(ws.to_dict())
    assert again.domain == ws.domain and again.fingerprint == ws.fingerprint


def _workshop_with(tmp_path, extra: str) -> Path:
    text = WORKSHOP.read_text().replace("lk:roles ( ws:tool ws:drive ws:finish ws:state ws:place ) .",
                                        "lk:roles ( ws:tool ws:drive ws:finish ws:state ws:place ) ;\n" + extra)
    path = tmp_path / "ws.ttl"
    path.write_text(text)
    return path


def test_declared_roles_are_checked(tmp_path):
    ok = Schema.from_turtle(_workshop_with(tmp_path, "lk:placeRoles ( ws:place ) ; lk:rolePriority ( ws:state ) ."))
    assert ok.domain.place_roles == ("place",) and ok.domain.role_priority[0] == "state"
    with pytest.raises(SchemaError, match="not one of its lk:roles"):
        Schema.from_turtle(_workshop_with(tmp_path, "lk:placeRoles ( ws:shelf ) ."))
    with pytest.raises(SchemaError, match="must be single-valued and mutable"):
        Schema.from_turtle(_workshop_with(tmp_path, "lk:placeRoles ( ws:tool ) ."))
    with pytest.raises(SchemaError, match="lists a role twice"):
        Schema.from_turtle(_workshop_with(tmp_path, "lk:inferRoles ( ws:state ws:state ) ."))
    with pytest.raises(SchemaError, match="unknown role"):
        Schema(Schema.from_turtle(WORKSHOP).roles, domain=Domain(place_roles=("shelf",)))


def test_infer_and_search_need_declared_or_given_roles():
    from linkkb import KnowledgeBase
    from linkkb.ontology import QueryError

    kb = KnowledgeBase(schema=str(WORKSHOP))
    kb.observe({"tool": "drill", "drive": "electric", "state": "charged", "place": "charging dock"}, object_id=1)
    with pytest.raises(QueryError, match="declares no default roles to infer"):
        kb.infer(reasoner="prior")
    with pytest.raises(QueryError, match="declares no search targets"):
        kb.search({"tool": "drill"}, reasoner="prior")
    hits = kb.search({"tool": "drill"}, reasoner="prior", roles=["place"])
    assert hits.mode == "marginal" and hits.hits[0].roles == ("place",)


def test_a_schema_without_annotations_gets_plain_question_phrases_and_a_clear_search_error():
    from linkkb.adapters.language.parser import CommandParser, LanguageError

    p = CommandParser(Schema.from_turtle(WORKSHOP))
    assert p.parse("what place is the drill").targets == ["place"]
    assert p.parse("which coating has the hammer").targets == ["finish"]
    with pytest.raises(LanguageError, match="declares no lk:searchTargets"):
        p.parse("find the drill").query(p.schema)


def test_a_description_in_words_needs_no_search_targets():
    from linkkb.adapters.language.resolve import description_query

    q = description_query(Schema.from_turtle(WORKSHOP), "the electric drill")
    assert dict(q.known) == {"tool": "drill", "drive": "electric"}
