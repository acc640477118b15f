"""LINK-AE and LINK-AR on a small synthetic world with an n-ary dependency (fast: tiny models).

World: roles a, b (3 values each, uniform), y = (a + b) mod 3 (each of a, b alone says nothing about y:
only the pair does), a noise role d, and a multi-valued role m holding m<a> plus sometimes one more.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch  # a hard dependency of linkkb: never skipped

from linkkb.ontology import Dataset, ModelError, Observation, QueryBatch, Role, Schema
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.link_ae import LinkAE, masked_examples  # noqa: E402
from linkkb.reasoners.link_ar import LinkAR  # noqa: E402
from linkkb.reasoners.metrics import candidate_mask, missing_one, quick_mrr  # noqa: E402

SCHEMA = Schema([Role("a", ("a0", "a1", "a2")), Role("b", ("b0", "b1", "b2")), Role("y", ("y0", "y1", "y2")),
                 Role("d", ("d0", "d1", "d2", "d3")), Role("m", ("m0", "m1", "m2", "m3"), multi_valued=True)],
                name="xor-world")
SMALL = {"d_model": 32, "n_heads": 2, "d_ff": 32, "dropout": 0.0, "weight_decay": 4e-6, "lr": 1e-2,
         "batch_size": 64, "epochs": 40, "max_steps": 10000, "eval_steps": 1, "patience": 40}
# link-ae: 4 heads of 8 dims and pair_drop 0.2: with 2 heads, or pair_drop 0.5 (which keeps both a
# and b in only 1/4 of the y examples), the xor needs more than 40 epochs
MODELS = {"link-ae": (LinkAE, {"n_heads": 4, "pair_drop": 0.2}),
          "link-ar": (LinkAR, {"orders_per_epoch": 2, "lr": 3e-3, "epochs": 60, "patience": 60})}


def world(n: int, seed: int, prefix: str) -> Dataset:
    rng = np.random.default_rng(seed)
    obs = []
    for i in range(n):
        a, b, d = rng.integers(3), rng.integers(3), rng.integers(4)
        pairs = [("a", f"a{a}"), ("b", f"b{b}"), ("y", f"y{(a + b) % 3}"), ("d", f"d{d}"), ("m", f"m{a}")]
        if rng.random() < 0.5:
            pairs.append(("m", f"m{3 if a != 3 else 0}"))
        obs.append(Observation(tuple(dict.fromkeys(pairs)), f"{prefix}{i}", f"{prefix}{i}"))
    return Dataset.from_observations(SCHEMA, obs, name="xor")


TRAIN, VALID, TEST = world(400, 0, "tr"), world(100, 1, "va"), world(100, 2, "te")


@pytest.fixture(scope="module", params=list(MODELS))
def fitted(request):
    cls, extra = MODELS[request.param]
    return cls(SCHEMA, **{**SMALL, **extra}).fit(TRAIN, VALID, seed=0)


def queries() -> QueryBatch:
    """Assorted queries: 0 knowns, partial knowns, a multi-valued target with a known value."""
    v = {name: SCHEMA.value_id(*name.split(":")) for name in
         ["a:a1", "b:b2", "d:d0", "m:m1", "y:y0"]}
    known = [[], [v["a:a1"]], [v["a:a1"], v["b:b2"]], [v["b:b2"], v["d:d0"], v["a:a1"]], [v["m:m1"], v["a:a1"]],
             [v["y:y0"]]]
    target = [SCHEMA.role_id(r) for r in ["y", "y", "y", "y", "m", "a"]]
    return QueryBatch.from_lists(known, target)


def test_contract_rows_sum_to_one_and_zero_outside_candidates(fitted):
    q = queries()
    p = fitted.predict(q)
    assert p.shape == (len(q), SCHEMA.n_values)
    np.testing.assert_allclose(p.sum(1), 1.0, atol=1e-9)
    assert np.all(p[~candidate_mask(SCHEMA, q)] == 0.0)
    assert np.all(p >= 0)
    # the multi-valued target's known value (m1) is not a candidate
    assert p[4, SCHEMA.value_id("m", "m1")] == 0.0


def test_zero_knowns_is_a_prior(fitted):
    q = QueryBatch.from_lists([[]], [SCHEMA.role_id("d")])
    p = fitted.predict(q)[0]
    np.testing.assert_allclose(p.sum(), 1.0, atol=1e-9)
    assert np.all(p[SCHEMA.role_slice("d")] > 0.1)          # d is uniform: no value is ruled out


def test_order_of_knowns_does_not_matter(fitted):
    q = queries()
    rng = np.random.default_rng(0)
    base = fitted.predict(q)
    for _ in range(3):
        perm = q.known.copy()
        for row in perm:
            n = int((row >= 0).sum())
            row[:n] = row[:n][rng.permutation(n)]
            rng.shuffle(row)                                # padding anywhere, too
        np.testing.assert_allclose(fitted.predict(QueryBatch(perm, q.target)), base, atol=1e-6)


def test_learns_the_nary_dependency(fitted):
    a, b, y = (SCHEMA.role_id(r) for r in "aby")
    # y given (a, b, d, m): determined; chance MRR over 3 values is (1 + 1/2 + 1/3) / 3 = 0.61
    q, true, _ = missing_one(TEST)
    on_y = SCHEMA.value_role[true] == y
    sub = QueryBatch(q.known[on_y], q.target[on_y])
    assert quick_mrr(fitted.predict(sub), SCHEMA, sub, true[on_y]) > 0.95
    if fitted.name == "link-ar":
        # y given a only is uniform. LINK-AR is trained on every subset size (random orders), so it
        # must not invent a binary rule; LINK-AE is trained on missing-one contexts only.
        qa = QueryBatch.from_lists([[SCHEMA.value_id("a", "a1")]], [y])
        assert fitted.predict(qa)[0][SCHEMA.role_slice("y")].max() < 0.8   # a rule would give ~1
    # whole missing-one task: clearly above the uniform baseline
    uniform = np.where(candidate_mask(SCHEMA, q), 1.0, 0.0)
    assert quick_mrr(fitted.predict(q), SCHEMA, q, true) > quick_mrr(uniform, SCHEMA, q, true) + 0.15


def test_attention_over_knowns(fitted):
    q = queries()
    att = fitted.attention(q)
    assert att.shape == q.known.shape
    assert np.all(att[q.known < 0] == 0) and np.all(att >= 0)
    assert np.all(att.sum(1) <= 1.0 + 1e-6)


@pytest.mark.parametrize("name", list(MODELS))
def test_deterministic_given_seed(name):
    cls, extra = MODELS[name]
    cfg = {**SMALL, **extra, "epochs": 3}
    p1 = cls(SCHEMA, **cfg).fit(TRAIN, VALID, seed=3).predict(queries())
    p2 = cls(SCHEMA, **cfg).fit(TRAIN, VALID, seed=3).predict(queries())
    assert np.array_equal(p1, p2)


def test_save_load_roundtrip_and_schema_check(fitted, tmp_path):
    fitted.save(tmp_path / "m")
    loaded = load_model(tmp_path / "m", SCHEMA)
    assert type(loaded) is type(fitted)
    assert np.array_equal(loaded.predict(queries()), fitted.predict(queries()))
    other = Schema([Role("a", ("a0", "a1"))], name="other")
    with pytest.raises(ModelError):
        load_model(tmp_path / "m", other)


def test_fit_without_valid_splits_off_objects():
    m = LinkAE(SCHEMA, **{**SMALL, "epochs": 2}).fit(TRAIN, None, seed=0)
    assert m.fit_info["valid_rows"] > 0 and m.fit_info["train_rows"] + m.fit_info["valid_rows"] == len(TRAIN)


def test_grouping_is_order_free():
    # two observations that differ only in m's second value: masking it gives one group, two targets
    rows = [Observation((("a", "a0"), ("m", "m0"), ("m", "m1")), "o1", "1"),
            Observation((("a", "a0"), ("m", "m0"), ("m", "m2")), "o2", "2")]
    known, target, truth, counts = masked_examples(Dataset.from_observations(SCHEMA, rows))
    m0, m1, m2 = (SCHEMA.value_id("m", v) for v in ("m0", "m1", "m2"))
    a0 = SCHEMA.value_id("a", "a0")
    groups = {(tuple(k.tolist()), int(t)): sorted(v) for k, t, v in zip(known, target, truth)}
    assert groups[((a0, m0), SCHEMA.role_id("m"))] == [m1, m2]
    assert groups[((a0, m1), SCHEMA.role_id("m"))] == [m0]


def test_unknown_loss_is_refused():
    with pytest.raises(ModelError):
        LinkAE(SCHEMA, loss="hinge")


# ---- the shared transformer layer -------------------------------------------------------------------
def test_dropout_keeps_the_rate_and_the_mean():
    from linkkb.reasoners.torch_util import dropout

    torch.manual_seed(0)
    x = torch.ones(200_000)
    y = dropout(x, 0.3, True)
    kept = (y > 0).float().mean().item()
    assert abs(kept - (1 - 38 / 128)) < 0.005          # p rounded to 1/128: 0.3 -> 38/128
    assert abs(y.mean().item() - 1.0) < 0.01            # inverted: E[y] = x
    assert torch.equal(dropout(x, 0.3, False), x) and torch.equal(dropout(x, 0.0, True), x)
    assert torch.count_nonzero(dropout(x, 1.0, True)) == 0
    torch.manual_seed(1)
    a = dropout(x, 0.5, True)
    torch.manual_seed(1)
    assert torch.equal(a, dropout(x, 0.5, True))        # torch's generator: seeded fits repeat
    g = torch.ones(1000, requires_grad=True)
    torch.manual_seed(2)
    out = dropout(g, 0.5, True)
    out.sum().backward()
    assert torch.equal(g.grad, out.detach())            # the gradient passes where the mask kept


def test_forward_ids_is_the_vocabulary_forward():
    """LINK-AR trains with keys given as ids (``forward_ids``) and answers with keys as a
    vocabulary mask (``forward``): the same layer, so the same numbers for the same visible sets."""
    from linkkb.reasoners.torch_util import Block

    torch.manual_seed(0)
    V, d, B, L = 30, 16, 5, 6
    block = Block(d, 4, 32, dropout=0.3).eval()
    tokens, extra = torch.randn(V, d), torch.randn(1, 1, d)
    key_ids = torch.stack([torch.randperm(V)[:L] for _ in range(B)])          # distinct values per row
    allowed = torch.rand(B, L, L) < 0.5
    x_q = torch.randn(B, L, d)
    visible = torch.zeros(B, L, V, dtype=torch.bool)
    for b in range(B):
        for i in range(L):
            visible[b, i, key_ids[b][allowed[b, i]]] = True
    with torch.no_grad():
        by_ids = block.forward_ids(x_q, tokens, key_ids, allowed, extra)
        by_mask, _ = block(x_q, tokens, visible, extra)
    assert torch.allclose(by_ids, by_mask, atol=1e-5)
