"""Shared fixtures: a small LINK-schema KB, a real ``linkkb serve`` of it, and a tiny counting reasoner
registered as a plugin."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

from linkkb.ontology import Observation, load_schema
from linkkb.reasoners.base import Reasoner, normalise_rows
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.registry import Registry

# a remote store used without --kb keeps kb.json and its models under linkkb's data home: never the user's
os.environ["LINKKB_HOME"] = tempfile.mkdtemp(prefix="linkkb-home-")

registry_module = sys.modules["linkkb.reasoners.registry"]   # the module (the package exports a function so named)


class CountReasoner(Reasoner):
    """p(v | known) = count(rows holding known and v) / count(rows holding known); uniform if none.

    The chain rule over it is the exact joint of the training counts, so tests can check the KB's
    joint answers against brute-force counting. Counts its predict calls."""

    name = "test-count"
    description = "exact conditional frequencies (tests only)"
    exact_joint = True
    calls = 0

    def fit(self, train, valid=None, seed=0, progress=False):
        self.rows = [set(r.tolist()) for r in train.rows]
        return self

    def predict(self, queries):
        type(self).calls += 1
        scores = np.zeros((len(queries), self.schema.n_values))
        for i, known in enumerate(queries.known_lists()):
            k = set(known.tolist())
            for row in self.rows:
                if k <= row:
                    scores[i, list(row)] += 1.0
        return normalise_rows(scores, queries, self.schema)

    def state(self):
        return {"rows": np.array([[1 if v in r else 0 for v in range(self.schema.n_values)] for r in self.rows],
                                 dtype=np.int8)}

    def load_state(self, tensors):
        self.rows = [set(np.flatnonzero(r).tolist()) for r in tensors["rows"]]


class _Plugin:
    """A plugin object contributing the test reasoner."""

    @hookimpl
    def linkkb_reasoners(self):
        return [CountReasoner]


@pytest.fixture
def count_reasoner(monkeypatch) -> type[CountReasoner]:
    """The test reasoner, registered with a fresh registry that stands in for the process-wide one
    during this test only (so it cannot leak into tests that do not ask for it)."""
    fresh = Registry()
    fresh.register(_Plugin(), name="tests:count")
    monkeypatch.setattr(registry_module, "_REGISTRY", fresh)
    CountReasoner.calls = 0
    return CountReasoner


@pytest.fixture(scope="session")
def schema():
    """The LINK schema (the household world's); a module about another schema defines its own."""
    return load_schema("link")


@pytest.fixture(scope="session")
def bayes(schema):
    """The exact reasoner of the household world."""
    from linkkb.reasoners.bayes import Bayes

    return Bayes(schema)


def make_observations() -> list[Observation]:
    """Eight observations of five objects, some with a moved object (mutable location)."""
    rows = [
        ("1", "cup", "glass", "kitchen", "in_sink", "wet", "2026-01-01T10:00:00Z"),
        ("1", "cup", "glass", "kitchen", "in_cabinet", "dry", "2026-01-01T12:00:00Z"),
        ("2", "cup", "glass", "dining_room", "on_dining_table", "dry", "2026-01-01T10:00:00Z"),
        ("3", "cup", "plastic", "kitchen", "in_sink", "wet", "2026-01-01T10:00:00Z"),
        ("4", "bowl", "glass", "kitchen", "in_cabinet", "dry", "2026-01-01T10:00:00Z"),
        ("4", "bowl", "glass", "dining_room", "on_dining_table", "dry", "2026-01-01T11:00:00Z"),
        ("5", "sponge", "foam", "kitchen", "in_sink", "wet", "2026-01-01T10:00:00Z"),
        ("5", "sponge", "foam", "bathroom", "in_bathtub", "damp", "2026-01-01T11:00:00Z"),
    ]
    return [Observation.make({"class": c, "material": m, "room": r, "location": loc, "dampness": d,
                              "color": ["white", "blue"] if c == "cup" else ["green"]},
                             object_id=o, instance_id=str(i), time=t)
            for i, (o, c, m, r, loc, d, t) in enumerate(rows)]


@pytest.fixture
def observations() -> list[Observation]:
    return make_observations()


@contextlib.contextmanager
def serve_kb(folder: Path, *options: str) -> Iterator[tuple[str, subprocess.Popen]]:
    """``linkkb serve --kb folder *options`` on a free loopback port, the folder first filled with
    ``make_observations()``; yields (base URL, process) once healthy and stops the server after."""
    from linkkb import KnowledgeBase
    from servers import serve_folder

    with KnowledgeBase("link", path=folder) as kb:
        kb.observe(make_observations())
    with serve_folder(folder, *options) as running:
        yield running


@pytest.fixture(scope="session")
def sparql_server(tmp_path_factory):
    """One real ``oxigraph serve`` on loopback for the session (the remote 'sparql' store's tests)."""
    from servers import oxigraph_serve

    with oxigraph_serve(tmp_path_factory.mktemp("oxigraph-server")) as base:
        yield base


@pytest.fixture(params=["oxigraph", "memory", "sparql"])
def store_kind(request, monkeypatch) -> str:
    """Every store kind; 'sparql' is the real server above, emptied for each test and found by the
    KB through the LINKKB_SPARQL_* environment variables (so tests say only store='sparql')."""
    if request.param == "sparql":
        import httpx

        base = request.getfixturevalue("sparql_server")
        httpx.post(base + "/update", data={"update": "DROP ALL"}, timeout=10).raise_for_status()
        monkeypatch.setenv("LINKKB_SPARQL_ENDPOINT", base + "/query")
        monkeypatch.setenv("LINKKB_SPARQL_GSP", base + "/store")
    return request.param


@pytest.fixture
def kb(store_kind):
    from linkkb import KnowledgeBase

    kb = KnowledgeBase("link", store=store_kind)
    kb.observe(make_observations())
    return kb
