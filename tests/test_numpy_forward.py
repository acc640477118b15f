"""The torch-free answer path (``reasoners/numpy_forward.py``): a stored torch reasoner loaded to
answer gives torch's answers without importing torch.

For each covered reasoner (and the config switches that change its forward pass) a tiny model is
trained with torch, saved, loaded back with ``answer_only=True`` and compared with the torch model on
queries with 0-3 knowns, a multi-valued target with known values, and every target role.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import zlib

import numpy as np
import pytest

from linkkb.knowledge_base import KnowledgeBase
from linkkb.ontology import Dataset, ModelError, Observation, QueryBatch, Role, Schema
from linkkb.reasoners.base import WEIGHTS_FILE, model_hash
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.numpy_forward import AnswerOnly
from linkkb.reasoners.registry import create, get_answerer, get_reasoner, registry

TORCH_REASONERS = ("link-ae", "link-ar", "link-ae-paper", "link-ar-paper", "logreg", "tucker", "tucker-plus")
ANSWERERS = {name: get_answerer(name) for name in TORCH_REASONERS}

SCHEMA = Schema([Role("class", ("cup", "bowl", "plate")), Role("material", ("glass", "metal", "wood")),
                 Role("room", ("kitchen", "bath", "study")), Role("tag", ("t0", "t1", "t2", "t3"), multi_valued=True)],
                name="np-world")
LOOP = {"max_steps": 120, "eval_steps": 40, "patience": 3, "threads": 1}
LINK = {**LOOP, "d_model": 16, "n_heads": 2, "d_ff": 16, "dropout": 0.1}
TUCK = {**LOOP, "d_e": 8, "d_r": 4, "input_dropout": 0.1, "hidden_dropout1": 0.1, "hidden_dropout2": 0.1}
CASES = {
    "link-ae": ("link-ae", LINK),
    "link-ae-bce-linear": ("link-ae", {**LINK, "loss": "bce", "linear": True}),
    "link-ar": ("link-ar", LINK),
    "link-ar-linear": ("link-ar", {**LINK, "linear": True, "calibrate": "global"}),
    "link-ae-paper": ("link-ae-paper", {**LINK, "epochs": 20}),
    "link-ar-paper": ("link-ar-paper", {**LINK, "epochs": 20}),
    "logreg": ("logreg", {**LOOP, "search": {}}),
    "tucker": ("tucker", TUCK),
    "tucker-plus": ("tucker-plus", {**TUCK, "combine_steps": 30}),
    "tucker-plus-average": ("tucker-plus", {**TUCK, "combine": "average"}),
}


def world(n: int, seed: int) -> Dataset:
    """class decides material, material and class decide room; tags: class's tag plus random ones."""
    rng = np.random.default_rng(seed)
    obs = []
    for i in range(n):
        c = int(rng.integers(3))
        m = c if rng.random() < 0.8 else int(rng.integers(3))
        r = (c + m) % 3 if rng.random() < 0.8 else int(rng.integers(3))
        tags = sorted({c} | set(rng.choice(4, size=int(rng.integers(0, 3)), replace=False).tolist()))
        pairs = [("class", SCHEMA.role("class").values[c]), ("material", SCHEMA.role("material").values[m]),
                 ("room", SCHEMA.role("room").values[r])] + [("tag", f"t{t}") for t in tags]
        obs.append(Observation(tuple(pairs), f"o{seed}-{i // 3}", f"i{seed}-{i}"))
    return Dataset.from_observations(SCHEMA, obs, name="np-world")


def queries() -> QueryBatch:
    v = lambda pair: SCHEMA.value_id(*pair.split("="))                                   # noqa: E731
    rows = [([], "room"), (["class=cup"], "room"), (["class=bowl", "material=metal"], "room"),
            (["class=plate", "material=wood", "tag=t1"], "room"), ([], "class"), (["room=bath"], "class"),
            (["material=glass"], "tag"), (["tag=t0", "tag=t2"], "tag"), (["class=cup", "tag=t0"], "tag"),
            (["room=study", "tag=t3"], "material"), (["tag=t0", "tag=t1", "tag=t2", "tag=t3"], "tag")]
    return QueryBatch.from_lists([sorted(v(p) for p in known) for known, _ in rows],
                                 [SCHEMA.role_id(t) for _, t in rows])


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """case -> (the torch model as trained, its folder)."""
    train, valid = world(240, 0), world(60, 1)
    out = {}
    for case, (name, cfg) in CASES.items():
        model = create(name, SCHEMA, **cfg).fit(train, valid, seed=0)
        out[case] = model, model.save(tmp_path_factory.mktemp("models") / case)
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_numpy_answers_are_torch_answers(saved, case):
    trained, folder = saved[case]
    answers = load_model(folder, SCHEMA, answer_only=True)
    assert isinstance(answers, ANSWERERS[trained.name]) and isinstance(answers, AnswerOnly)
    q = queries()
    p_np, p_torch = answers.predict(q), trained.predict(q)
    np.testing.assert_allclose(p_np, p_torch, rtol=1e-5, atol=1e-6)
    assert p_np[-1].sum() == 0 and p_torch[-1].sum() == 0          # all four tags known: no candidate left
    for i in range(len(q) - 1):                                     # the same ranking of the candidates
        cand = np.flatnonzero(p_torch[i] > 0)
        assert list(cand[np.argsort(-p_np[i, cand], kind="stable")]) == \
            list(cand[np.argsort(-p_torch[i, cand], kind="stable")]), f"query {i}"
    assert not np.allclose(p_torch[1], p_torch[3])                  # the knowns matter (a trained model)
    if hasattr(trained, "attention"):
        np.testing.assert_allclose(answers.attention(q), trained.attention(q), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("case", ["link-ar", "tucker-plus"])
def test_answer_only_model_keeps_the_model_identity(saved, case, tmp_path):
    trained, folder = saved[case]
    answers = load_model(folder, SCHEMA, answer_only=True)
    cls = get_reasoner(trained.name)
    assert (answers.name, answers.version, answers.exact_joint) == (cls.name, cls.version, cls.exact_joint)
    assert answers.config == trained.config and answers.fit_info == json.loads(
        (folder / "config.json").read_text())["fit_info"]
    np.testing.assert_array_equal(answers.temperature, trained.temperature)
    assert model_hash(answers) == hashlib.sha256((folder / WEIGHTS_FILE).read_bytes()).hexdigest()
    with pytest.raises(ModelError, match="loaded to answer only"):
        answers.fit(world(30, 2))
    back = answers.torch_model()
    assert type(back) is type(trained)
    np.testing.assert_array_equal(back.predict(queries()), trained.predict(queries()))
    again = load_model(answers.save(tmp_path / "again"), SCHEMA)               # saved again: the same model
    assert type(again) is type(trained) and again.config == trained.config
    np.testing.assert_array_equal(again.predict(queries()), trained.predict(queries()))


def test_every_torch_reasoner_has_an_answerer():
    declared = {n for n in registry().names() if get_answerer(n) is not None}
    assert declared == set(TORCH_REASONERS)                   # and the numpy reasoners answer themselves
    for name, cls in ANSWERERS.items():
        assert issubclass(cls, AnswerOnly)
        torch_cls = get_reasoner(name)
        assert (cls.name, cls.version, cls.exact_joint) == (torch_cls.name, torch_cls.version, torch_cls.exact_joint)
        assert cls.torch_class == f"{torch_cls.__module__}:{torch_cls.__name__}"


def test_torch_on_request_and_for_folders_numpy_cannot_read(saved, tmp_path, monkeypatch):
    trained, folder = saved["link-ar"]
    assert type(load_model(folder, SCHEMA)) is type(trained)                     # the default: torch
    monkeypatch.setenv("LINKKB_TORCH_ANSWERS", "1")
    assert type(load_model(folder, SCHEMA, answer_only=True)) is type(trained)
    monkeypatch.delenv("LINKKB_TORCH_ANSWERS")
    # weights that do not fit: the torch reasoner is asked, and its error names the problem
    from safetensors.numpy import load_file, save_file

    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "config.json").write_text((folder / "config.json").read_text())
    tensors = load_file(str(folder / WEIGHTS_FILE))
    del tensors["net.fcn.bias"]
    save_file(tensors, str(broken / WEIGHTS_FILE))
    with pytest.raises(ModelError, match="weights do not fit the link-ar model.*fcn.bias"):
        load_model(broken, SCHEMA, answer_only=True)


HEAVY = ("import sys, json; heavy = lambda: sorted(m for m in sys.modules if m.split('.')[0] in "
         "('torch', 'fastapi', 'uvicorn', 'starlette') or m.startswith('rdflib.plugins.sparql'))")


def test_import_linkkb_imports_nothing_heavy():
    out = subprocess.run([sys.executable, "-c", HEAVY + "; import linkkb; print(json.dumps(heavy()))"],
                         capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(out.stdout) == []


def test_ask_with_a_stored_link_ar_model_does_not_import_torch(tmp_path):
    """The whole ``linkkb ask --kb`` process: no torch, no SPARQL engine, no web stack; and the
    answer is the torch model's."""
    kb = KnowledgeBase("link", path=tmp_path / "kb")
    for i in range(30):
        kb.observe({"class": "cup" if i % 2 else "bowl", "material": "glass" if i % 3 else "ceramic",
                    "location": "in_sink" if i % 2 else "on_shelf"}, object_id=f"o{i}")
    kb.train("link-ar", **LINK)
    kb.close()
    probe = HEAVY + ("; from linkkb.app.cli import main; code = main(sys.argv[1:]); "
                     "print(json.dumps(heavy()), file=sys.stderr); sys.exit(code)")
    out = subprocess.run([sys.executable, "-c", probe, "ask", "class=cup material=glass", "--target", "location",
                          "--kb", str(tmp_path / "kb"), "--reasoner", "link-ar", "--json", "--top", "3"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stderr.strip().splitlines()[-1]) == []
    got = json.loads(out.stdout)
    kb = KnowledgeBase(path=tmp_path / "kb", read_only=True)
    try:
        torch_model = load_model(tmp_path / "kb" / "models" / "link-ar", kb.schema)      # torch, the reference
        want = kb.ask("class=cup material=glass", target="location", reasoner=torch_model, top_k=3).as_dict()
    finally:
        kb.close()
    assert got["reasoner"] == "link-ar" and len(got["values"]) == 3
    assert got["values"] == want["values"]
    np.testing.assert_allclose(got["probs"], want["probs"], rtol=1e-5)


# ---- every declared answerer against its torch forward, on random weights and random queries ----------
#: config switches that change a forward pass, over the small LINK / TuckER sizes above
VARIANTS = {"link-ae": [{"loss": "bce", "linear": True}, {"ensemble": 2}], "link-ar": [{"linear": True}, {"ensemble": 3}],
            "tucker-plus": [{"combine": "average"}]}
SMALL = {"link-ae": LINK, "link-ar": LINK, "link-ae-paper": LINK, "link-ar-paper": LINK, "tucker": TUCK,
         "tucker-plus": TUCK}


def declared_answerers() -> list[tuple[str, dict]]:
    """(reasoner, config) for every reasoner the registry knows a numpy answerer of (from its card)."""
    names = [n for n in registry().names() if get_answerer(n) is not None]
    return [(n, {**SMALL.get(n, LOOP), **v}) for n in names for v in [{}, *VARIANTS.get(n, [])]]


def random_weights(model, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Weights of the shape ``model``'s networks have, drawn at random (variances and counts positive),
    with a random temperature per role."""
    from linkkb.reasoners.torch_util import module_state

    out = {"temperature": rng.uniform(0.5, 2.0, SCHEMA.n_roles)}
    for i in range(int(model.config["ensemble"])):
        for k, v in module_state(model.build(model.config)).items():
            if v.dtype.kind != "f":
                draw = v
            elif k.endswith(("running_var", "counts")):
                draw = rng.uniform(0.5, 2.0, v.shape)
            else:
                draw = rng.normal(0.0, 0.5, v.shape)
            out[f"{'net' if i == 0 else f'member{i}'}.{k}"] = np.asarray(draw, dtype=v.dtype)
    return out


def random_queries(rng: np.random.Generator, n: int = 64) -> QueryBatch:
    """Queries with 0-4 random knowns (at most one value of a single-valued role) and a random target."""
    known, target = [], []
    for _ in range(n):
        pairs = []
        for r, role in enumerate(SCHEMA.roles):
            if rng.random() < 0.4:
                vals = rng.choice(len(role.values), size=int(rng.integers(1, 3)) if role.multi_valued else 1,
                                  replace=False)
                pairs += [SCHEMA.value_id(role.name, role.values[int(v)]) for v in vals]
        known.append(sorted(pairs))
        target.append(int(rng.integers(SCHEMA.n_roles)))
    return QueryBatch.from_lists(known, target)


@pytest.mark.parametrize("name,config", declared_answerers(),
                         ids=[f"{n}-{i}" for i, (n, _) in enumerate(declared_answerers())])
def test_every_declared_answerer_is_its_torch_forward(name, config):
    """The numpy answerer the reasoner's card declares gives the torch reasoner's answers (to float32
    rounding) for the same random weights, on random queries: the two forward passes agree."""
    rng = np.random.default_rng(zlib.crc32(repr((name, sorted(config.items()))).encode()))
    torch_model = create(name, SCHEMA, **config)
    tensors = random_weights(torch_model, rng)
    torch_model.load_state(tensors)
    answers = get_answerer(name)(SCHEMA, torch_model.config, tensors)
    assert answers.torch_class == get_reasoner(name).card.target
    q = random_queries(rng)
    p_np, p_torch = answers.predict(q), torch_model.predict(q)
    assert p_torch.shape == (len(q), SCHEMA.n_values) and np.isfinite(p_torch).all()
    np.testing.assert_allclose(p_np, p_torch, rtol=1e-4, atol=1e-6)
    assert np.ptp(p_torch[p_torch > 0]) > 1e-3                      # random weights: the answers are not flat
