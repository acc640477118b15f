"""The OpenAPI document says what the service does: schemathesis drives a real ``linkkb serve`` from
it (a fixed seed, a short budget) and every response must match it, with no server error.

``positive_data_acceptance`` is left out: it expects a 2xx for every request the schema allows, but
no JSON schema can list the lexicon (role and value names), a reasoner's options or SPARQL's
grammar, so a well-formed request naming an unknown value gets its 422 by design."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from conftest import serve_kb
from servers import AUTH, TOKEN

SEED, EXAMPLES = 1, 15


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzzed") / "kb"
    with serve_kb(folder, "--token", TOKEN, "--reasoner", "cooccur", "--query-timeout", "5") as (url, _):
        yield url


def test_every_operation_documents_its_bodies_statuses_and_error_schema(base):
    spec = httpx.get(base + "/openapi.json", headers=AUTH).json()
    assert "HTTPValidationError" not in spec["components"]["schemas"]
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            codes = set(op["responses"])
            assert "400" in codes, (method, path)               # a Host this server does not serve
            if path != "/health":
                assert "401" in codes, (method, path)
            for code, r in op["responses"].items():
                if code.startswith(("4", "5")):
                    ref = r["content"]["application/json"]["schema"]["$ref"]
                    assert ref.endswith("/ErrorOut"), (method, path, code)
            if method == "post":
                assert {"413", "requestBody"} <= codes | set(op), (method, path)
    sparql = spec["paths"]["/sparql"]["post"]
    assert {"application/sparql-query", "application/sparql-update", "application/x-www-form-urlencoded"} <= \
        set(sparql["requestBody"]["content"])
    assert {"200", "204", "403", "415"} <= set(sparql["responses"])
    assert "application/sparql-results+json" in spec["paths"]["/sparql"]["get"]["responses"]["200"]["content"]


def test_schemathesis_finds_no_failure(base, tmp_path):
    binary = Path(sys.executable).with_name("schemathesis")
    command = str(binary) if binary.exists() else shutil.which("schemathesis")
    assert command, "schemathesis is not installed: pip install -e '.[test]'"
    r = subprocess.run([command, "run", base + "/openapi.json", "-H", f"Authorization: Bearer {TOKEN}",
                        "--seed", str(SEED), "--max-examples", str(EXAMPLES), "--workers", "1",
                        "--request-timeout", "30", "--exclude-checks", "positive_data_acceptance"],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)   # its cache goes there
    out = r.stdout + r.stderr
    cases = re.search(r"(\d+) generated, (\d+) passed", out)
    assert r.returncode == 0 and cases and cases.group(1) == cases.group(2), out[-4000:]
    assert int(cases.group(1)) >= 200                          # the budget really ran
    print(f"schemathesis: {cases.group(0)}, seed {SEED}, {EXAMPLES} examples an operation")


def test_the_document_validates_and_declares_the_bearer_token(base):
    from openapi_spec_validator import validate

    spec = httpx.get(base + "/openapi.json", headers=AUTH).json()
    validate(spec)
    assert spec["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"
    ids = [op["operationId"] for ops in spec["paths"].values() for op in ops.values()]
    assert len(ids) == len(set(ids))
    for path, ops in spec["paths"].items():
        for op in ops.values():
            assert op["security"] == ([] if path == "/health" else [{"bearer": []}]), path


def example_of(schema: dict, spec: dict, where: str):
    """A value built from the document's own examples: a property's first example, else an object of
    its required properties, an array of one item."""
    if "$ref" in schema:
        schema = spec["components"]["schemas"][schema["$ref"].rsplit("/", 1)[1]]
    if schema.get("examples"):
        return schema["examples"][0]
    if "example" in schema:
        return schema["example"]
    if schema.get("type") == "array":
        return [example_of(schema["items"], spec, where + ".0")]
    if schema.get("type") == "object" or "properties" in schema:
        props = schema.get("properties", {})
        return {k: example_of(props[k], spec, f"{where}.{k}") for k in props
                if k in schema.get("required", []) or props[k].get("examples")}
    for member in schema.get("anyOf", []):
        if member.get("type") != "null":
            return example_of(member, spec, where)
    pytest.fail(f"the document gives no example for {where}")


def test_every_example_in_the_document_is_accepted(base):
    spec = httpx.get(base + "/openapi.json", headers=AUTH).json()
    posted = []
    for path, ops in spec["paths"].items():
        content = ops.get("post", {}).get("requestBody", {}).get("content", {}).get("application/json")
        if content is None:
            continue
        schema = spec["components"]["schemas"][content["schema"]["$ref"].rsplit("/", 1)[1]]
        for body in schema.get("examples") or [example_of(schema, spec, path)]:       # whole requests, else built
            r = httpx.post(base + path, json=body, headers=AUTH, timeout=300)
            assert r.status_code < 300, (path, body, r.text)
            posted.append(path)
    assert {"/ask", "/observations", "/search", "/train"} <= set(posted)


@pytest.mark.parametrize("path, body, field", [
    ("/ask", '{"known": {"class": {"cup": NaN}}, "target": "room"}', "known"),
    ("/ask", '{"known": {"class": {"cup": -Infinity}}, "target": "room"}', "known"),
    ("/observations", '{"observations": [{"properties": {"class": "cup"}, "object_id": NaN}]}',
     "observations.0.object_id"),
    ("/train", '{"reasoner": "cooccur", "config": {"lr": Infinity}}', "config.lr"),
    ("/reload", '{"model_dir": "' + "m" * 5000 + '"}', "model_dir"),
])
def test_non_finite_numbers_and_oversized_fields_are_422_naming_the_field(base, path, body, field):
    r = httpx.post(base + path, content=body, headers={**AUTH, "Content-Type": "application/json"}, timeout=60)
    assert r.status_code == 422 and r.json()["field"] == field, r.text
