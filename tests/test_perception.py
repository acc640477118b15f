"""Perception adapters: detector labels and scores, material probabilities, colors in CIELAB, binned
readings (edges tested), merging with conflicts, bad input, and PROV-O when stored."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.adapters.perception import (DetectorLabels, PerceptionError, Reading, color_reading, detection,
                                        material_reading, merge, record, size_from_bbox, srgb_to_lab,
                                        temperature, weight)
from linkkb.ontology import load_schema
from linkkb.ontology.evidence import LIKELIHOOD, belief, likelihood
from linkkb.reasoners.bayes import Bayes


# ---- detector ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("label_set,label,cls", [
    ("coco", "cup", "cup"), ("coco", "wine glass", "cup"), ("coco", "bottle", "bottle"), ("coco", "bowl", "bowl"),
    ("coco", "fork", "fork"), ("open_images", "Mug", "cup"), ("open_images", "Frying pan", "pan"),
    ("open_images", "Tin can", "can"), ("open_images", "Spatula", "spatula"),
])
def test_shipped_mapping_covers_household_labels(label_set, label, cls):
    pairs = DetectorLabels.load().lookup(label_set, label)
    assert ("class", cls) in pairs


@pytest.mark.parametrize("label", ["knife", "spoon", "book", "cell phone", "remote"])
def test_labels_without_a_class_are_reported_by_name_not_guessed(label):
    d = detection({label: 0.8, "cup": 0.1})
    assert label in d.unmapped
    assert d.reading is not None and d.reading.soft.as_dict()["cup"] == pytest.approx(0.1)


def test_unknown_label_is_reported():
    d = detection({"flux capacitor": 0.5, "cup": 0.4})
    assert d.unmapped == ("flux capacitor",)


def test_scores_become_a_likelihood_over_classes():
    d = detection({"cup": 0.6, "wine glass": 0.2, "bowl": 0.1})
    assert d.reading.soft.kind == LIKELIHOOD
    lik = d.reading.soft.as_dict()
    assert lik["cup"] == pytest.approx(0.8) and lik["bowl"] == pytest.approx(0.1)
    others = [c for c in load_schema("link").role("class").values if c not in DetectorLabels.load().classes("coco")]
    assert "sponge" in others                          # COCO cannot name a sponge: the classes it cannot name
    assert sum(lik[c] for c in others) == pytest.approx(0.1)   # share the mass it left over
    assert ("material", ("glass",)) in [(r.role, r.values) for r in d.implied]


def test_user_mapping_extends_the_shipped_one(tmp_path):
    f = tmp_path / "labels.json"
    f.write_text(json.dumps({"coco": {"spoon": "ladle"}, "my-detector": {"scrubber": "sponge"}}))
    labels = DetectorLabels.load(extra=f)
    assert labels.lookup("coco", "spoon") == (("class", "ladle"),)
    d = detection({"scrubber": 0.9}, label_set="my-detector", labels=labels)
    assert d.reading.soft.as_dict()["sponge"] == pytest.approx(0.9)


def test_user_mapping_to_an_unknown_class_is_refused(tmp_path):
    f = tmp_path / "labels.json"
    f.write_text(json.dumps({"coco": {"spoon": "spon"}}))
    with pytest.raises(PerceptionError, match="spoon"):
        DetectorLabels.load(extra=f)


@pytest.mark.parametrize("bad,match", [
    ({"cup": 0.7, "bowl": 0.6}, "sum to 1.300"),
    ({"cup": -0.1}, r"\[0, 1\]"),
    ({"cup": math.nan}, r"\[0, 1\]"),
    ({"cup": "high"}, "not a number"),
    ({}, "no labels"),
    ([("cup",)], "malformed"),
    ("cup", "malformed"),
])
def test_malformed_detector_output_is_refused(bad, match):
    with pytest.raises(PerceptionError, match=match):
        detection(bad)


def test_independent_scores_may_sum_above_one():
    d = detection({"cup": 0.7, "bowl": 0.6}, independent=True)
    assert d.reading.soft.as_dict()["cup"] == pytest.approx(0.7)


def test_detector_evidence_is_weighed_by_the_context():
    """Virtual evidence from a detector unsure between cup and bowl, with the KB's context: the answer
    equals the exact posterior with the likelihood applied by hand."""
    schema = load_schema("link")
    kb, bayes = KnowledgeBase(schema), Bayes(schema)
    d = detection({"cup": 0.5, "bowl": 0.5})
    got = kb.ask({"location": "in_sink", "class": d.reading.soft}, target="material", reasoner=bayes)
    prior = kb.ask({"location": "in_sink"}, target="class", reasoner=bayes)
    lik = d.reading.soft.as_dict()
    w = {c: lik.get(c, 0) * prior[c] for c in prior.values}
    z = sum(w.values())
    want = sum(w[c] / z * kb.ask({"location": "in_sink", "class": c}, target="material", reasoner=bayes)["glass"]
               for c in w if w[c] > 0)
    assert got["glass"] == pytest.approx(want, rel=1e-9)


# ---- material ----------------------------------------------------------------------------------------
def test_material_probabilities_ground_through_synonyms():
    r, unmapped = material_reading({"steel": 0.5, "wooden": 0.3, "fabric": 0.2})
    assert r.soft.kind == LIKELIHOOD and r.soft.as_dict() == {"metal": 0.5, "wood": 0.3}
    assert unmapped == ["fabric"]


def test_material_prior_correction():
    r, _ = material_reading({"glass": 0.5, "plastic": 0.5}, prior={"glass": 0.25, "plastic": 0.75})
    lik = r.soft.as_dict()
    assert lik["glass"] / lik["plastic"] == pytest.approx(3.0)


@pytest.mark.parametrize("bad,match", [({"glass": 0.5, "plastic": 0.2}, "sum to 0.700"),
                                       ({"glass": 1.2, "plastic": -0.2}, r"\[0, 1\]"),
                                       ({"fabric": 1.0}, "no probability on any ontology material")])
def test_bad_material_output(bad, match):
    with pytest.raises(PerceptionError, match=match):
        material_reading(bad)


# ---- color ---------------------------------------------------------------------------------------------
def test_cielab_of_reference_whites_and_blacks():
    assert srgb_to_lab([255, 255, 255]) == pytest.approx([100, 0, 0], abs=0.01)
    assert srgb_to_lab([0, 0, 0]) == pytest.approx([0, 0, 0], abs=0.01)
    assert srgb_to_lab([255, 0, 0]) == pytest.approx([53.24, 80.09, 67.20], abs=0.05)   # standard value


@pytest.mark.parametrize("rgb,name", [((250, 250, 245), "white"), ((10, 10, 10), "black"), ((210, 30, 40), "red"),
                                      ((20, 60, 210), "blue"), ((20, 140, 60), "green"), ((250, 225, 30), "yellow"),
                                      ((130, 130, 135), "silver"), ((110, 30, 150), "purple")])
def test_mean_color_names_the_nearest_ontology_color(rgb, name):
    assert color_reading(mean=rgb).values[0] == name


def test_every_referenced_color_is_its_own_nearest():
    from linkkb.ontology.vocabulary import load_vocabulary

    for name, rgb in load_vocabulary().srgb.items():
        assert color_reading(mean=rgb).values == (name,)


def test_multicolored_region_gives_several_colors():
    rng = np.random.default_rng(0)
    red = np.clip(rng.normal([200, 20, 30], 8, (600, 3)), 0, 255)
    white = np.clip(rng.normal([245, 245, 245], 5, (400, 3)), 0, 255)
    img = np.concatenate([red, white]).reshape(25, 40, 3)
    assert set(color_reading(region=img).values) == {"red", "white"}
    blue = np.clip(rng.normal([30, 80, 200], 8, (400, 3)), 0, 255)
    three = np.concatenate([red, white, blue])
    assert set(color_reading(region=three).values) == {"red", "white", "blue", "colorful"}


@pytest.mark.parametrize("bad,match", [((256, 0, 0), "outside 0..255"), ((-1, 0, 0), "outside 0..255"),
                                       ((1, 2), "3 channels"), (("a", 0, 0), "numbers"),
                                       ((math.nan, 0, 0), "NaN")])
def test_bad_rgb_is_refused(bad, match):
    with pytest.raises(PerceptionError, match=match):
        color_reading(mean=bad)


# ---- binned readings -------------------------------------------------------------------------------------
def test_temperature_bins_and_edges():
    lo, hi = load_schema("link").role("temperature").bins.edges
    assert temperature(lo - 1e-9).values == ("cold",)
    assert temperature(lo).values == ("room_temperature",)        # on the edge: the upper bin (strict <)
    assert temperature(hi - 1e-9).values == ("room_temperature",)
    assert temperature(hi).values == ("hot",)
    assert temperature(-50).values == ("cold",) and temperature(300).values == ("hot",)


@pytest.mark.parametrize("c", [-50.001, 300.5, 1000, -273.15])
def test_temperature_out_of_range_is_refused(c):
    with pytest.raises(PerceptionError, match=r"-50\.\.300 C"):
        temperature(c)


def test_weight_units_and_edges():
    lo, hi = load_schema("link").role("weight").bins.edges
    assert weight(lo * 1000 - 1e-6, "g").values == ("light",)
    assert weight(lo, "kg").values == ("medium",)
    assert weight(lo * 1000, "g").values == weight(lo, "kg").values
    assert weight(hi, "kg").values == ("heavy",)
    with pytest.raises(PerceptionError, match="negative"):
        weight(-1, "g")
    with pytest.raises(PerceptionError, match="unit"):
        weight(1, "lb")


def test_size_from_bounding_box_bins_the_volume():
    lo, hi = load_schema("link").role("size").bins.edges
    side = lo ** (1 / 3)
    assert size_from_bbox((side * 0.999, side, side)).values == ("small",)
    assert size_from_bbox((lo, 1.0, 1.0)).values == ("medium",)          # volume exactly on the edge
    assert size_from_bbox((hi, 1.0, 1.0)).values == ("large",)
    for bad in [(0.1, 0.1), (0.1, -0.1, 0.1), (100, 200, 300), ("a", 1, 1)]:
        with pytest.raises(PerceptionError):
            size_from_bbox(bad)


# ---- merge ----------------------------------------------------------------------------------------------
def test_merge_reports_conflicts_and_leaves_the_role_out():
    m = merge([temperature(4, sensor="probe"), temperature(30, sensor="ir-camera"), weight(300, "g")])
    assert "temperature" not in m.hard and m.hard["weight"] == ["medium"]
    assert len(m.conflicts) == 1 and "probe says cold" in str(m.conflicts[0]) and "ir-camera" in str(m.conflicts[0])


def test_merge_unites_colors_and_multiplies_likelihoods():
    a = Reading("class", "det-a", soft=likelihood({"cup": 0.8, "bowl": 0.2}))
    b = Reading("class", "det-b", soft=likelihood({"cup": 0.5, "bowl": 0.5, "can": 1.0}))
    m = merge([a, b, color_reading(mean=(250, 250, 250)), color_reading(mean=(200, 20, 30), sensor="cam2")])
    assert m.soft["class"].as_dict() == pytest.approx({"cup": 0.4, "bowl": 0.1})
    assert m.hard["color"] == ["white", "red"]


def test_merge_likelihoods_that_exclude_each_other_conflict():
    a = Reading("class", "det-a", soft=likelihood({"cup": 1.0}))
    b = Reading("class", "det-b", soft=likelihood({"bowl": 1.0}))
    m = merge([a, b])
    assert "class" not in m.soft and "rule out every value" in str(m.conflicts[0])


def test_merge_hard_value_against_soft_evidence():
    soft = Reading("material", "classifier", soft=likelihood({"glass": 0.9, "plastic": 0.1}))
    agree = merge([soft, Reading("material", "spectrometer", values=("glass",))])
    assert agree.hard["material"] == ["glass"] and agree.notes
    clash = merge([soft, Reading("material", "spectrometer", values=("metal",))])
    assert "material" not in clash.hard and clash.conflicts


def test_merge_gives_a_query_with_both_kinds_of_evidence():
    d = detection({"cup": 0.7, "bowl": 0.2})
    m = merge([d.reading, temperature(5), color_reading(mean=(250, 250, 250))])
    q = m.query(["room", "location"])
    kinds = {r: (v if isinstance(v, str) else v.kind) for r, v in q.known}
    assert kinds == {"class": LIKELIHOOD, "temperature": "cold", "color": "white"}
    kb = KnowledgeBase("link")
    dist = kb.ask(q, reasoner=Bayes(kb.schema), top_k=3)
    assert len(dist) == 3 and dist.roles == ("room", "location")


def test_record_stores_observation_with_prov_o_per_reading():
    kb = KnowledgeBase("link")
    m = merge([temperature(4, sensor="probe", time="2026-12-12T10:00:00Z"), weight(300, "g"),
               temperature(30, sensor="ir-camera")])
    iri = record(kb, m, object_id="mug-1")
    obs = kb.observations("mug-1")
    assert len(obs) == 1 and obs[0].iri == iri and dict(obs[0].pairs) == {"weight": "medium"}
    rows = kb.sparql(f"""SELECT ?sensor ?conf ?t ?role WHERE {{ <{iri}> prov:wasGeneratedBy ?run .
        ?run prov:used ?r . ?r prov:wasAttributedTo ?s ; lk:confidence ?conf ; prov:generatedAtTime ?t ; lk:role ?role .
        ?s rdfs:label ?sensor }}""")
    assert {r["sensor"] for r in rows} == {"probe", "scale", "ir-camera"}
    assert any(r["t"].isoformat().startswith("2026-12-12T10:00:00") for r in rows)    # an xsd:dateTime
    assert len(kb.dataset()) == 1                       # provenance nodes are not observations


def test_record_with_nothing_hard_writes_nothing():
    kb = KnowledgeBase("link")
    m = merge([temperature(4, sensor="a"), temperature(30, sensor="b")])
    with pytest.raises(PerceptionError, match="no hard value"):
        record(kb, m, object_id="x")
    assert kb.store.count() == 0


# ---- choices and bad arguments -------------------------------------------------------------------------
def _class_posterior(d, **kw):
    schema = load_schema("link")
    return KnowledgeBase(schema).ask({"class": d.reading.soft}, target="class", reasoner=Bayes(schema), **kw)


def test_a_confident_detection_stays_confident():
    """The classes the detector cannot name share one "other" score, so "cup 0.8" gives a class
    posterior near 0.8 (the household prior is near uniform); renormalising trusts the detector more."""
    other = _class_posterior(detection({"cup": 0.8}))
    closed = _class_posterior(detection({"cup": 0.8}, unnamed="renormalise"))
    assert 0.75 < other["cup"] < 0.85 and closed["cup"] > 0.95
    assert other.best == closed.best == "cup"


def test_the_class_posterior_given_a_soft_class_reading():
    schema = load_schema("link")
    kb, bayes = KnowledgeBase(schema), Bayes(schema)
    soft = detection({"cup": 0.5, "bowl": 0.3}).reading.soft
    got = kb.ask({"location": "in_sink", "class": soft}, target="class", reasoner=bayes)
    prior = kb.ask({"location": "in_sink"}, target="class", reasoner=bayes)
    lik = soft.as_dict()
    z = sum(lik[c] * prior[c] for c in prior.values)
    for c in prior.values:
        assert got[c] == pytest.approx(lik[c] * prior[c] / z, rel=1e-9, abs=1e-12)
    jeffrey = kb.ask({"class": belief({"cup": 0.7, "bowl": 0.3}, "class")}, target="class", reasoner=bayes)
    assert jeffrey["cup"] == pytest.approx(0.7) and jeffrey["bowl"] == pytest.approx(0.3)
    joint = kb.ask({"class": soft}, target=["class", "material"], reasoner=bayes)
    assert sum(p for (c, _), p in joint if c == "cup") == pytest.approx(_class_posterior(detection(
        {"cup": 0.5, "bowl": 0.3}))["cup"], rel=1e-9)


def test_pair_and_dict_forms_take_the_same_soft_values():
    schema = load_schema("link")
    kb, bayes = KnowledgeBase(schema), Bayes(schema)
    soft = {"glass": 0.7, "plastic": 0.3}
    as_dict = kb.ask({"class": "cup", "material": soft}, target="location", reasoner=bayes)
    as_pairs = kb.ask([("class", "cup"), ("material", soft)], target="location", reasoner=bayes)
    virtual = likelihood(soft, "material")
    assert dict(as_dict.top(50)) == pytest.approx(dict(as_pairs.top(50)))
    assert dict(kb.ask([("material", virtual)], target="location", reasoner=bayes).top(50)) == pytest.approx(
        dict(kb.ask({"material": virtual}, target="location", reasoner=bayes).top(50)))


@pytest.mark.parametrize("kw,match", [({"k": 0}, "k=0"), ({"k": -1}, "k=-1"), ({"k": "3"}, "k='3'"),
                                      ({"k": True}, "k=True"), ({"max_pixels": 0}, "max_pixels=0"),
                                      ({"min_share": 1.5}, "min_share"), ({"margin": -1}, "margin"),
                                      ({"scale": 100}, "scale=100")])
def test_bad_color_arguments_are_perception_errors(kw, match):
    with pytest.raises(PerceptionError, match=match):
        color_reading(region=np.zeros((4, 3)), **kw)


def test_rgb_in_0_1_is_refused_or_read_with_its_scale():
    with pytest.raises(PerceptionError, match="scale=1"):
        color_reading(mean=(0.9, 0.1, 0.1))
    with pytest.raises(PerceptionError, match="scale=1"):
        color_reading(region=np.full((10, 3), 0.5))
    assert color_reading(mean=(0.9, 0.1, 0.1), scale=1).values == color_reading(mean=(229.5, 25.5, 25.5)).values
    assert color_reading(mean=(0.9, 0.1, 0.1), scale=1).values == ("red",)
    assert color_reading(mean=(1, 1, 1)).values == ("black",)           # whole numbers: 8-bit
    assert color_reading(mean=(0.9, 0.1, 0.1), scale=255).values == ("black",)
    with pytest.raises(PerceptionError, match="outside 0..1"):
        color_reading(mean=(200, 0, 0), scale=1)


def test_an_implausible_weight_is_refused():
    with pytest.raises(PerceptionError, match="implausible"):
        weight(1e30, "kg")
    with pytest.raises(PerceptionError, match="implausible"):
        weight(2e6, "g")
    assert weight(2e6, "g", max_kg=5000).values


@pytest.mark.parametrize("kw,match", [({"unnamed": "renormalize"}, "renormalise"), ({"unnamed": "drop"}, "unnamed"),
                                      ({"floor": -1}, "floor"), ({"floor": 1}, "floor")])
def test_bad_detection_arguments(kw, match):
    with pytest.raises(PerceptionError, match=match):
        detection({"cup": 0.8}, **kw)
