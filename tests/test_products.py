"""Product worlds (``linkkb.ontology.generators.products``) and their exact ``bayes`` posterior.

The posterior is checked against brute-force enumeration of the whole joint (the class, every true
value of every role, every subset of each multi-valued role, the reporting and noise channels) on
tiny worlds, built from the generative description alone rather than from the tree's messages.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from linkkb.ontology import Dataset, QueryBatch
from linkkb.ontology.generators.products import (DEV_SEEDS, TEST_SEEDS, generate_products, product_seeds,
                                                 products_from_schema_name)
from linkkb.reasoners.bayes import Bayes

TINY = dict(n_classes=3, max_roles=5, max_values=3, n_products=12, instances_per_product=3, noise=0.1,
            missing=0.1)


def brute_force(w, known: dict[int, object], target: int) -> np.ndarray:
    """P(reported target value, knowns) over the target's values, by enumerating the joint.
    ``known``: role -> reported value index (a set of indices for a multi-valued role)."""
    roles = w.roles
    singles = [i for i, r in enumerate(roles) if r.kind == "base"]
    multis = [i for i, r in enumerate(roles) if r.kind == "multi"]
    subsets = {m: [set(s) for n in range(1, roles[m].n_values + 1)
                   for s in itertools.combinations(range(roles[m].n_values), n)] for m in multis}
    out = np.zeros(roles[target].n_values)
    for c in range(w.shape.n_classes):
        for xs in itertools.product(*[range(roles[i].n_values) for i in singles]):
            x = {0: c, **dict(zip(singles, xs))}
            p = w.p_c[c]
            for i in singles:
                par = x[roles[i].parent] if roles[i].parent >= 0 else 0
                p *= w.table[i][c, par, x[i]]
            for sets in itertools.product(*[subsets[m] for m in multis]):
                q = p
                s_of = dict(zip(multis, sets))
                for m in multis:
                    par = x[roles[m].parent] if roles[m].parent >= 0 else 0
                    pres = w.table[m][c, par]
                    pm = np.prod([pres[v] if v in s_of[m] else 1 - pres[v] for v in range(len(pres))])
                    q *= pm / (1 - np.prod(1 - pres))
                for r, o in known.items():
                    q *= w.applies[r][c]
                    if roles[r].kind == "multi":
                        q *= float(set(o) <= s_of[r])
                    else:
                        q *= w.noise_matrix(r)[x[r], o]
                q *= w.applies[target][c]
                if roles[target].kind == "multi":
                    out += q * np.array([float(v in s_of[target]) for v in range(roles[target].n_values)])
                else:
                    out += q * w.noise_matrix(target)[x[target]]
    return out


def query(w, known: dict[int, object], target: int) -> QueryBatch:
    s = w.schema
    ids = []
    for r, o in known.items():
        for v in (sorted(o) if isinstance(o, (set, frozenset)) else [o]):
            ids.append(s.role_slice(r).start + v)
    return QueryBatch(np.array([ids or [-1]], dtype=np.int64) if ids else np.full((1, 1), -1, dtype=np.int64),
                      np.array([target], dtype=np.int64))


@pytest.mark.parametrize("seed", [1, 2, 5])
def test_posterior_matches_brute_force(seed):
    w = generate_products(seed, **TINY)
    model = Bayes(w.schema)
    rng = np.random.default_rng(seed)
    checked = 0
    for obs in w.observations[:12]:
        d = {w.schema.role_id(r): vs for r, vs in obs.as_dict().items()}
        for target in d:
            known = {}
            for r, vs in d.items():
                idx = [w.schema.value_id(w.schema.role_names[r], v) - w.schema.role_slice(r).start for v in vs]
                if w.roles[r].kind == "multi":
                    keep = set(idx) - ({idx[0]} if r == target else set())
                    if keep:
                        known[r] = keep
                elif r != target and rng.random() < 0.7:
                    known[r] = idx[0]
            exact = brute_force(w, known, target)
            got = model.predict(query(w, known, target))[0, w.schema.role_slice(target)]
            cand = np.ones(len(exact), dtype=bool)
            if target in known:
                cand[list(known[target])] = False
            want = exact[cand] / exact[cand].sum()
            np.testing.assert_allclose(got[cand] / got[cand].sum(), want, rtol=1e-7, atol=1e-10)
            checked += 1
    assert checked >= 20


def class_marginals(w) -> dict[int, np.ndarray]:
    """P(true value of each single-valued role | class), [c, K], by pushing down the tree."""
    out = {}
    for i, r in enumerate(w.roles[1:], start=1):
        if r.kind == "multi":
            continue
        par = out[r.parent] if r.parent >= 0 else np.ones((w.shape.n_classes, 1))
        out[i] = np.einsum("cp,cpk->ck", par, w.table[i])
    return out


def test_asking_a_containers_only_role_says_the_product_is_a_container():
    """With nothing known, P(fullness) is the mixture over classes weighted by how often each class
    reports fullness, not by the class prior alone."""
    w = next(w for w in map(generate_products, range(40))
             if "fullness" in [r.name for r in w.roles] and not w.container.all())
    t = [r.name for r in w.roles].index("fullness")
    assert w.roles[t].containers_only
    got = Bayes(w.schema).predict(QueryBatch(np.full((1, 1), -1, dtype=np.int64), np.array([t])))
    got = got[0, w.schema.role_slice(t)]
    marg = class_marginals(w)[t] @ w.noise_matrix(t)
    weights = w.p_c * w.applies[t]
    want = weights @ marg / weights.sum()
    np.testing.assert_allclose(got, want, rtol=1e-9)
    plain = w.p_c @ marg
    assert np.abs(plain - want).max() > 1e-3          # the applicability matters in this world


def test_worlds_vary_and_are_deterministic():
    a, b = generate_products(3), generate_products(3)
    assert [o.pairs for o in a.observations[:50]] == [o.pairs for o in b.observations[:50]]
    shapes = {(generate_products(s).shape.n_classes, generate_products(s).shape.n_products) for s in DEV_SEEDS}
    assert len(shapes) >= 8
    for s in DEV_SEEDS:
        w = generate_products(s)
        assert 60 <= w.shape.n_products <= 300
        assert max(r.n_values for r in w.roles) >= 30            # location: many values
        assert any(r.kind == "multi" for r in w.roles)
    cross = [s for s in DEV_SEEDS if any(r.parent >= 0 and generate_products(s).roles[r.parent].level != r.level
                                         for r in generate_products(s).roles[1:])]
    assert len(cross) >= 3                                      # situations that depend on fixed properties
    assert set(DEV_SEEDS).isdisjoint(TEST_SEEDS)
    assert product_seeds("test") == TEST_SEEDS
    with pytest.raises(ValueError, match="unknown world family"):
        product_seeds("train")


def test_containers_only_role_is_absent_for_other_classes():
    w = next(w for w in map(generate_products, DEV_SEEDS)
             if "fullness" in [r.name for r in w.roles] and not w.container.all())
    classes = w.schema.roles[0].values
    reported = [(w.container[classes.index(d["class"][0])], "fullness" in d)
                for d in (o.as_dict() for o in w.observations) if "class" in d]
    containers = [has for is_c, has in reported if is_c]
    others = [has for is_c, has in reported if not is_c]
    assert np.mean(containers) > 0.7 and np.mean(others) < 0.15     # noisy class reports blur it a little


def test_schema_name_rebuilds_the_world_and_bayes_beats_chance():
    w = generate_products(4)
    assert products_from_schema_name(w.schema.name).schema.fingerprint == w.schema.fingerprint
    assert products_from_schema_name("world-4") is None
    from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank, summarise

    _, _, test = w.split(0)
    batch, true, _ = missing_one(test)
    scores = Bayes(w.schema).predict(batch)
    assert np.allclose(scores.sum(1), 1.0)
    mrr = summarise(realistic_rank(scores, true, candidate_mask(w.schema, batch)))["mrr"]
    assert 0.4 < mrr < 1.0
    assert isinstance(w.dataset(), Dataset) and w.dataset().name == "products-4"


def test_unknown_shape_parameter_is_named():
    with pytest.raises(ValueError, match="did you mean 'n_products'"):
        generate_products(0, n_product=5)


def test_linkkb_evaluate_reads_a_product_world_from_its_files(tmp_path, capsys):
    from linkkb.app.cli import main
    from linkkb.world_files import write_world_files

    w = generate_products(6, n_products=30, instances_per_product=3)
    files = write_world_files(w, tmp_path, formats=("jsonl", "pkl"))
    assert main(["evaluate", "--data", str(files["pkl"]), "--schema", str(files["schema"]),
                 "--reasoners", "bayes,prior", "--quiet"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line.split()[:1] in (["bayes"], ["prior"])}
    assert float(rows["bayes"][1]) > float(rows["prior"][1])          # MRR: the ceiling above the prior
