"""The paper recipes (link-ae-paper, link-ar-paper) and the class-level training signal.

A small world with classes: two classes, two objects each, several instances per object; the
object-level roles (material, colour) are fixed per object, the situation role (place) is not.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from linkkb.ontology import Dataset, ModelError, Observation, Role, Schema
from linkkb.reasoners.loading import load_model
from linkkb.reasoners.link_ar import class_level_rows
from linkkb.reasoners.recipes import RECIPES, recipe_config
from linkkb.reasoners.registry import create, get_reasoner
from linkkb.reasoners.torch_util import class_level_examples, masked_examples, object_weights
from linkkb.reasoners.training import Run, Schedule, train

SCHEMA = Schema([Role("class", ("cup", "pan")), Role("material", ("glass", "metal", "wood")),
                 Role("place", ("sink", "shelf", "stove"), mutable=True)], name="cups")
# object -> (class, material); instances per object differ (1, 2, 3, 6) so object weighting matters
OBJECTS = {"o1": ("cup", "glass", 1), "o2": ("cup", "wood", 2), "o3": ("pan", "metal", 3), "o4": ("pan", "metal", 6)}


def data() -> Dataset:
    obs = []
    for obj, (cls, mat, n) in OBJECTS.items():
        for i in range(n):
            place = ("sink", "shelf", "stove")[i % 3]
            obs.append(Observation((("class", cls), ("material", mat), ("place", place)), obj, f"{obj}-{i}"))
    return Dataset.from_observations(SCHEMA, obs, name="cups")


def test_class_level_examples_pool_a_class_over_its_objects_and_weigh_one_row():
    d = data()
    known, target, counts = class_level_examples(d, SCHEMA.role_id("class"), 1.0)
    assert len(target) == 4                                   # 2 classes x 2 other roles
    assert torch.all(known.sum(1) == 1)                       # the class alone is known
    cup, mat = SCHEMA.value_id("class", "cup"), SCHEMA.role_id("material")
    row = [i for i in range(4) if known[i, cup] and target[i] == mat][0]
    # cups: 1 glass instance and 2 wood ones -> 1/3, 2/3, summing to the weight 1
    assert counts[row, SCHEMA.value_id("material", "glass")].item() == pytest.approx(1 / 3)
    assert counts[row, SCHEMA.value_id("material", "wood")].item() == pytest.approx(2 / 3)
    _, _, heavy = class_level_examples(d, SCHEMA.role_id("class"), 2.5)
    np.testing.assert_allclose(heavy.sum(1).numpy(), 2.5, rtol=1e-6)


def test_object_weights_make_every_object_weigh_the_same():
    d = data()
    w = object_weights(d, 1.0)
    per_object = {o: w[d.object_ids == o].sum() for o in OBJECTS}
    np.testing.assert_allclose(list(per_object.values()), per_object["o1"])
    assert w.mean() == pytest.approx(1.0)                      # the learning rate keeps its meaning
    assert np.all(object_weights(d, 0.0) == 1.0)


def test_weighted_masked_examples_carry_the_row_weights():
    d = data()
    w = object_weights(d, 1.0)
    _, _, _, counts = masked_examples(d, w)
    _, _, _, plain = masked_examples(d)
    pairs = sum(len(r) for r in d.rows)
    assert sum(map(sum, plain)) == pairs                       # unweighted: one per masked pair
    assert sum(map(sum, counts)) == pytest.approx(sum(len(r) * wi for r, wi in zip(d.rows, w)))


def test_class_level_rows_are_the_distinct_class_value_pairs():
    rows = class_level_rows(data(), SCHEMA.role_id("class"))
    pairs = {tuple(int(v) for v in r) for r in rows}
    assert all(len(r) == 2 for r in rows) and len(pairs) == len(rows)
    # cups: glass, wood, sink, shelf (their 3 instances); pans: metal and the 3 places
    assert len(rows) == 4 + 4
    assert all(SCHEMA.value_role[r[0]] == SCHEMA.role_id("class") for r in rows)


def test_paper_recipe_is_the_public_tuned_config():
    cfg = get_reasoner("link-ae-paper").default_config()
    want = {"d_model": 240, "n_heads": 4, "d_ff": 180, "dropout": 0.2, "label_smoothing": 0.1, "lr": 5e-4,
            "weight_decay": 4e-6, "batch_size": 128, "epochs": 110, "loss": "bce", "class_level": 1.0,
            "grad_clip": 1.0, "expert": False, "pair_drop": 0.0}
    assert {k: cfg[k] for k in want} == want
    ar = get_reasoner("link-ar-paper").default_config()
    assert (ar["d_model"], ar["n_heads"], ar["d_ff"], ar["dropout"], ar["class_level"]) == (240, 4, 180, 0.2, 1.0)
    assert recipe_config("link-ae", "paper") == RECIPES["link-ae"]["paper"]
    with pytest.raises(ModelError, match="link-ae/paper"):
        recipe_config("link-ae", "tuned")


@pytest.mark.parametrize("name", ["link-ae-paper", "link-ar-paper"])
def test_paper_reasoners_train_answer_and_round_trip(name, tmp_path):
    d = data()
    small = {"d_model": 16, "n_heads": 2, "d_ff": 16, "epochs": 30, "eval_epochs": 5, "calibrate": False}
    m = create(name, SCHEMA, **small).fit(d, d, seed=0)
    steps_per_epoch = -(-m._target.shape[0] // 128) if name == "link-ae-paper" else -(-m._rows.shape[0] // 128)
    assert all(s % (5 * steps_per_epoch) == 0 for s, _, _ in m.fit_info["history"])   # every 5 epochs
    from linkkb.reasoners.metrics import missing_one

    q, true, _ = missing_one(d)
    p = m.predict(q)
    np.testing.assert_allclose(p.sum(1), 1.0, atol=1e-9)
    back = load_model(m.save(tmp_path / name))
    assert back.name == name
    np.testing.assert_array_equal(back.predict(q), p)          # same process: bit for bit


def test_gradient_clipping_bounds_each_step():
    net = torch.nn.Linear(4, 1)
    run = Run(net, torch.optim.SGD(net.parameters(), lr=1.0), None, grad_clip=0.5)
    before = [p.detach().clone() for p in net.parameters()]
    x = torch.full((8, 4), 100.0)

    def batches(rng):
        yield x

    train(run, batches, lambda model, b: (model(b) ** 2).mean(), lambda model: 0.0, np.random.default_rng(0),
          Schedule(max_steps=1, eval_steps=1, patience=1))
    moved = torch.sqrt(sum(((p.detach() - b) ** 2).sum() for p, b in zip(net.parameters(), before)))
    assert 0.0 < float(moved) <= 0.5 + 1e-6                     # lr 1 x a gradient clipped to norm 0.5


@pytest.mark.parametrize("name", ["link-ae", "link-ar"])
def test_ensemble_averages_members_in_torch_and_in_numpy(name, tmp_path):
    d = data()
    small = {"d_model": 16, "n_heads": 2, "d_ff": 16, "max_steps": 60, "eval_steps": 20, "expert": False}
    one = create(name, SCHEMA, **small).fit(d, d, seed=0)
    two = create(name, SCHEMA, **small, ensemble=2).fit(d, d, seed=0)
    assert len(two.members) == 2 and two.members[0] is two.net
    from linkkb.reasoners.metrics import missing_one

    q, _, _ = missing_one(d)
    with torch.inference_mode():                   # the first member is the single network, bit for bit
        k = torch.from_numpy(np.zeros((len(q), SCHEMA.n_values), dtype=bool))
        for i, row in enumerate(q.known):
            k[i, row[row >= 0]] = True
        t = torch.from_numpy(q.target)
        assert torch.equal(two.query_logits(two.members[0], k, t), one.query_logits(one.net, k, t))
        # the ensemble's logits are the mean of its members' log-probabilities over the candidates
        cand = two._role_values[t] & ~k
        lp = [torch.log_softmax(two.query_logits(m, k, t).double().masked_fill(~cand, float("-inf")), 1)
              for m in two.members]
        torch.testing.assert_close(two.answer_logits(k, t)[cand], ((lp[0] + lp[1]) / 2)[cand])
    p = two.predict(q)
    np.testing.assert_allclose(p.sum(1), 1.0, atol=1e-9)
    assert not np.allclose(p, one.predict(q))
    folder = two.save(tmp_path / "two")
    np.testing.assert_array_equal(load_model(folder).predict(q), p)
    answers = load_model(folder, answer_only=True)                # numpy: the same ensemble
    assert len(answers.member_W) == 2
    np.testing.assert_allclose(answers.predict(q), p, rtol=1e-5, atol=1e-6)


def test_ensemble_is_refused_where_it_is_not_implemented():
    with pytest.raises(ModelError, match="ensemble must be 1"):
        create("logreg", SCHEMA, ensemble=2)
    with pytest.raises(ModelError, match="or more"):
        create("link-ae", SCHEMA, ensemble=0)
