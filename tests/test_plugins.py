"""The plugin system from a third party's side: real distribution entry points, broken plugins,
failing reasoners, and the example plugin installed with pip.

Each test builds a FRESH ``Registry`` after putting its packages on ``sys.path``, exactly as a new
process would find them, so nothing leaks into the process-wide registry.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from linkkb.ontology import Dataset, Observation, QueryBatch, ReasonerError, Role, Schema
from linkkb.reasoners.base import Reasoner
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.metrics import candidate_mask, missing_one, quick_mrr
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.registry import (Registry, ReasonerFailure, check_prediction, create, guarded, safe_fit,
                                       safe_predict)

reg = sys.modules["linkkb.reasoners.registry"]   # the module (the package exports a function of that name)

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "linkkb-example-plugin"

SCHEMA = Schema([Role("class", ("cup", "fork")), Role("material", ("glass", "metal")),
                 Role("room", ("kitchen", "garage"))], name="plugin-test")


def tiny_dataset(n: int = 40) -> Dataset:
    """cups are glass and in the kitchen, forks metal and in the garage (the room 80% of the time)."""
    rng = np.random.default_rng(0)
    obs = []
    for i in range(n):
        c, m, r = ("cup", "glass", "kitchen") if i % 2 else ("fork", "metal", "garage")
        if rng.random() < 0.2:
            r = "garage" if r == "kitchen" else "kitchen"
        obs.append(Observation.make({"class": c, "material": m, "room": r}, object_id=i // 4, instance_id=i))
    return Dataset.from_observations(SCHEMA, obs, name="tiny")


GOOD_MODULE = '''
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.simple import Prior

class Majority(Prior):
    name = "tp-majority"
    description = "Third-party test reasoner (the prior under another name)"

@hookimpl
def linkkb_reasoners():
    return [Majority]
'''


def write_distribution(root: Path, dist: str, version: str, modules: dict[str, str],
                       entry_points: dict[str, str]) -> Path:
    """An installed distribution as pip leaves it: modules plus ``NAME-VERSION.dist-info`` with
    METADATA and entry_points.txt (group ``linkkb.reasoners``)."""
    root.mkdir(parents=True, exist_ok=True)
    for name, source in modules.items():
        (root / f"{name}.py").write_text(textwrap.dedent(source))
    info = root / f"{dist.replace('-', '_')}-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n")
    lines = "".join(f"{k} = {v}\n" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[linkkb.reasoners]\n{lines}")
    return root


def fresh_registry(monkeypatch, *paths: Path) -> Registry:
    for p in paths:
        monkeypatch.syspath_prepend(str(p))
    return Registry()


def _forget(*modules: str) -> None:
    for m in modules:
        sys.modules.pop(m, None)


def test_third_party_entry_point_registers_and_works(tmp_path, monkeypatch):
    root = write_distribution(tmp_path / "site", "tp-good", "1.2.3", {"tp_good": GOOD_MODULE},
                              {"majority": "tp_good"})
    try:
        registry = fresh_registry(monkeypatch, root)
        info = {i.name: i for i in registry.infos()}["tp-majority"]
        assert (info.version, info.package) == ("1.2.3", "tp-good")   # the distribution's version
        assert info.description.startswith("Third-party test reasoner")
        assert {"prior", "cooccur", "tucker", "tucker-plus"} <= {i.name for i in registry.infos()}
        data = tiny_dataset()
        model = registry.get("tp-majority")(SCHEMA).fit(data)
        batch, true, _ = missing_one(data)
        check_prediction(model, batch, model.predict(batch))
    finally:
        _forget("tp_good")


BROKEN_IMPORT = "import a_dependency_that_is_not_installed  # noqa\n"
BROKEN_HOOK = '''
from linkkb.reasoners.hookspec import hookimpl

@hookimpl
def linkkb_reasoners():
    raise RuntimeError("the plugin's hook is broken")
'''
BAD_CLASSES = '''
from linkkb.reasoners.hookspec import hookimpl
from linkkb.reasoners.simple import Prior

class Fine(Prior):
    name = "tp-fine"

class Thief(Prior):
    name = "prior"          # taken by linkkb's own prior

@hookimpl
def linkkb_reasoners():
    return [Fine, object, Thief]
'''


def test_broken_plugins_are_reported_and_skipped(tmp_path, monkeypatch):
    root = write_distribution(
        tmp_path / "site", "tp-mixed", "0.0.1",
        {"tp_good2": GOOD_MODULE.replace("tp-majority", "tp-majority2"), "tp_noimport": BROKEN_IMPORT,
         "tp_badhook": BROKEN_HOOK, "tp_badclasses": BAD_CLASSES},
        {"good": "tp_good2", "noimport": "tp_noimport", "badhook": "tp_badhook", "badclasses": "tp_badclasses"})
    try:
        registry = fresh_registry(monkeypatch, root)
        broken = {b.name: b for b in registry.broken()}
        assert broken["tp-mixed:noimport"].package == "tp-mixed"
        assert "ModuleNotFoundError" in broken["tp-mixed:noimport"].error
        assert "a_dependency_that_is_not_installed" in broken["tp-mixed:noimport"].error
        assert "the plugin's hook is broken" in broken["tp-mixed:badhook"].error
        assert "not a Reasoner subclass" in broken["tp-mixed:badclasses:object"].error
        assert "already taken by linkkb" in broken["tp-mixed:badclasses:prior"].error
        names = {i.name: i for i in registry.infos()}
        assert names["prior"].package == "linkkb" and "tp-majority2" in names and "tp-fine" in names
        data = tiny_dataset()
        for name in ("tp-majority2", "tp-fine", "prior", "cooccur"):     # all still work
            model = registry.get(name)(SCHEMA).fit(data)
            check_prediction(model, missing_one(data)[0], model.predict(missing_one(data)[0]))
        with pytest.raises(ReasonerError,
                           match="reasoner 'badhook' cannot be used: its plugin tp-mixed:badhook failed to load"):
            registry.get("badhook")
    finally:
        _forget("tp_good2", "tp_noimport", "tp_badhook", "tp_badclasses")


class FailsToFit(Reasoner):
    name = "fails-to-fit"

    def fit(self, train, valid=None, seed=0, progress=False):
        raise ValueError("cannot learn from this")


class FailsToPredict(Reasoner):
    name = "fails-to-predict"

    def fit(self, train, valid=None, seed=0, progress=False):
        return self

    def predict(self, queries):
        raise RuntimeError("out of memory (pretend)")


class BreaksContract(FailsToPredict):
    name = "breaks-contract"

    def predict(self, queries):
        return np.ones((len(queries), self.schema.n_values))          # not zero outside candidates


def test_fit_and_predict_failures_are_reported_and_skipped(tmp_path, monkeypatch):
    """The caller pattern of registry.py's docstring: safe_fit / safe_predict and ReasonerFailure."""
    registry = fresh_registry(monkeypatch)
    registry.register(type("plugin", (), {"linkkb_reasoners": staticmethod(
        hookimpl(lambda: [FailsToFit, FailsToPredict, BreaksContract]))})(), name="local-test")
    data = tiny_dataset()
    batch, true, _ = missing_one(data)
    results, failures = {}, {}
    for name in ("prior", "fails-to-fit", "fails-to-predict", "breaks-contract", "cooccur"):
        try:
            model = safe_fit(registry.get(name)(SCHEMA), data, seed=0)
            results[name] = quick_mrr(safe_predict(model, batch), SCHEMA, batch, true)
        except ReasonerFailure as f:
            failures[f.reasoner] = f
    assert set(results) == {"prior", "cooccur"} and results["cooccur"] > results["prior"]
    assert failures["fails-to-fit"].stage == "fit"
    assert isinstance(failures["fails-to-fit"].error, ValueError)
    assert "cannot learn from this" in str(failures["fails-to-fit"])
    assert failures["fails-to-predict"].stage == "predict"
    assert "out of memory" in str(failures["fails-to-predict"])
    assert "not candidates" in str(failures["breaks-contract"])
    # guarded works for any call and keeps the original as the cause
    with pytest.raises(ReasonerFailure) as info:
        guarded("x", int, "not a number", stage="parse")
    assert info.value.stage == "parse" and isinstance(info.value.__cause__, ValueError)


def test_check_prediction_names_each_broken_rule():
    model = create("prior", SCHEMA).fit(tiny_dataset())
    batch = QueryBatch.from_lists([[0], [1]], [2, 2])
    good = model.predict(batch)
    np.testing.assert_array_equal(check_prediction(model, batch, good), good)
    for bad, why in ((good[:1], "shape"), (good * 2, "sum to one"), (good * np.nan, "NaN"),
                     (-good, "negative"), (np.where(candidate_mask(SCHEMA, batch), 0, 0.5), "not candidates")):
        with pytest.raises(ReasonerFailure, match=why):
            check_prediction(model, batch, bad)


# ---- the example plugin, installed the way a user installs it -----------------------------------

@pytest.fixture(scope="module")
def installed_example(tmp_path_factory) -> Path:
    """``pip install`` of examples/linkkb-example-plugin into a private target folder (offline: no
    dependencies, no build isolation; setuptools is in the venv). Built from a copy so the source
    folder stays clean."""
    base = tmp_path_factory.mktemp("example")
    src = shutil.copytree(EXAMPLE, base / "src", ignore=shutil.ignore_patterns("build", "*.egg-info"))
    target = base / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                    "--no-index", "--disable-pip-version-check", "-t", str(target), str(src)],
                   check=True, capture_output=True, text=True, timeout=120)
    return target


def test_pip_installed_example_plugin_is_found_and_learns(installed_example, monkeypatch, tmp_path):
    try:
        registry = fresh_registry(monkeypatch, installed_example)
        info = {i.name: i for i in registry.infos()}["naive-bayes"]
        assert (info.package, info.version) == ("linkkb-example-plugin", "0.1.0")
        data = tiny_dataset()
        batch, true, _ = missing_one(data)
        model = safe_fit(registry.get("naive-bayes")(SCHEMA), data)
        probs = safe_predict(model, batch)
        prior = create("prior", SCHEMA).fit(data)
        assert quick_mrr(probs, SCHEMA, batch, true) > quick_mrr(prior.predict(batch), SCHEMA, batch, true)
        # save/load through the registry that knows it
        monkeypatch.setattr(reg, "_REGISTRY", registry)
        loaded = load_model(model.save(tmp_path / "nb"), SCHEMA)
        np.testing.assert_array_equal(loaded.predict(batch), probs)
    finally:
        _forget("linkkb_example_plugin")


def test_cli_lists_the_installed_plugin(installed_example):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(installed_example), os.environ.get("PYTHONPATH", "")])}
    linkkb = Path(sys.executable).with_name("linkkb")
    cmd = [str(linkkb)] if linkkb.exists() else [sys.executable, "-m", "linkkb.app.cli"]
    out = subprocess.run(cmd + ["reasoners"], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("naive-bayes"))
    assert "0.1.0" in line and "linkkb-example-plugin" in line
    assert any(ln.startswith("cooccur") for ln in out.stdout.splitlines())
