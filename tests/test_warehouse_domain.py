"""A second domain end to end: the warehouse schema (ontology/warehouse.ttl), its world with an exact
posterior (linkkb.ontology.generators.warehouse) and its lexicon, through import, train, ask, joint
ask, search, infer, find, object memory, the planner, language, evaluate, the CLI and the HTTP service
- the verbs the household runs, with no household default in the way."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import httpx
import networkx as nx
import numpy as np
import pytest

from linkkb import KnowledgeBase
from linkkb.adapters.language.parser import CommandParser
from linkkb.adapters.language.resolve import resolve
from linkkb.adapters.planner import expected_cost, home_from_dict, plan_search
from linkkb.adapters.planner.known_object import plan_known_object
from linkkb.app.cli import main
from linkkb.ontology import load_schema
from linkkb.ontology.generators.warehouse import (DATA_FILE, META_FILE, SLOTS, load_observations,
                                                  warehouse_world)
from linkkb.reasoners.bayes import Bayes
from linkkb.reasoners.evaluation import evaluate
from servers import serve_folder
from test_worlds import ask, brute_force, random_known

SITE = json.loads((Path(__file__).parent / "data" / "warehouse_site.json").read_text())


@pytest.fixture(scope="module")
def world():
    return warehouse_world()


@pytest.fixture(scope="module")
def kb(tmp_path_factory):
    folder = tmp_path_factory.mktemp("warehouse") / "kb"
    with KnowledgeBase("warehouse", path=folder) as k:
        k.import_file(DATA_FILE)
        k.train("cooccur")
        yield k


# ---- the schema, the world and its exact posterior --------------------------------------------
def test_the_schema_declares_the_warehouse_domain(world):
    s = load_schema("warehouse")
    assert s.domain.place_roles == ("zone", "slot") and s.domain.container("slot") == "zone"
    assert s.domain.search_targets == s.domain.infer_roles == ("zone", "slot")
    assert world.schema.role_names == s.role_names and world.schema.fingerprint == s.fingerprint


def test_every_slot_lies_in_one_zone(world):
    zone, slot = world.schema.role_id("zone"), world.schema.role_id("slot")
    table = world.table[slot][:, :, 0, :]                        # [state, zone, slot]
    names = world.roles[slot].values
    for z, zname in enumerate(world.roles[zone].values):
        inside = [names.index(x) for x in SLOTS[zname]]
        outside = np.setdiff1d(np.arange(len(names)), inside)
        assert np.all(table[:, z, outside] == 0) and np.allclose(table[:, z, inside].sum(-1), 1)


def test_the_shipped_data_is_the_worlds_and_matches_its_hash(world):
    meta = json.loads(META_FILE.read_text())
    assert hashlib.sha256(DATA_FILE.read_bytes()).hexdigest() == meta["sha256"]
    shipped = load_observations()
    assert len(shipped) == meta["n_instances"] == len(world.observations)
    same = sum(a.pairs == b.pairs and a.time == b.time for a, b in zip(shipped, world.observations))
    assert same >= 0.99 * len(shipped)      # a regenerated draw may differ where a float lands on an edge


@pytest.mark.parametrize("seed", [0, 1])
def test_bayes_matches_brute_force_enumeration(world, seed):
    model = Bayes(world.schema)
    rng = np.random.default_rng(seed)
    for t, spec in enumerate(world.roles):
        known = random_known(world, rng, t)
        known = dict(list(known.items())[:2])                  # small queries: enumerable joints
        expect = brute_force(world, known, spec.name, small=True)
        got = ask(model, world.schema, known, spec.name)
        assert got.keys() == expect.keys()
        for v in expect:
            assert got[v] == pytest.approx(expect[v], abs=1e-9), (spec.name, known, v)


def test_evaluate_puts_bayes_on_top(world):
    res = evaluate(["prior", "cooccur", "bayes"], data=world.dataset(), task="missing-one,object-search",
                   seeds=[0])
    mrr = {r.name: r.metric("missing-one")[0] for r in res.reasoners}
    assert mrr["bayes"] > mrr["cooccur"] > mrr["prior"]
    search = res.get("bayes").runs[0].tasks["object-search"].search
    assert set(search) == {"product", "joint"} and res.protocol["object_search"]["roles"] == ["zone", "slot"]


# ---- the KB's verbs ------------------------------------------------------------------------------
def test_ask_and_joint_ask(kb):
    d = kb.ask({"class": "gas_cylinder"}, "zone", reasoner="bayes")
    assert d.values[0] == "hazmat_cage"
    joint = kb.ask({"class": "gas_cylinder"}, ["zone", "slot"], reasoner="bayes")
    assert joint.values[0][0] == "hazmat_cage" and joint.values[0][1] in SLOTS["hazmat_cage"]
    # a true slot lies in its zone; a reported pair leaves it only through label noise (2% a role)
    assert 0 < sum(p for (z, s), p in joint if s not in SLOTS[z]) < 0.05


def test_search_ranks_zone_and_slot(kb):
    r = kb.search({"class": "pallet", "condition": "intact"}, reasoner="bayes")
    assert r.mode == "joint" and r.roles == ("zone", "slot") and r.hits[0]["zone"] == "bulk_storage"
    given = kb.search({"class": "pallet", "zone": "receiving"}, reasoner="cooccur")
    assert given.mode == "given-zone" and {h["zone"] for h in given} == {"receiving"}
    assert "zone" in r.table(3) and "slot" in r.table(3)


def test_infer_writes_the_schemas_place_roles(kb):
    report = kb.infer(reasoner="cooccur")
    assert report.written > 0 and report.skipped_observed > 0
    predicted = kb.sparql("SELECT DISTINCT ?r WHERE { GRAPH <urn:linkkb:predicted> "
                          "{ ?p <https://w3id.org/linkkb/ontology#role> ?r } }")
    roles = {str(row["r"]).rsplit("#", 1)[-1] for row in predicted}
    assert roles <= {"zone", "slot"} and roles


def test_object_memory_and_find(kb):
    oid = next(o.object_id for o in load_observations() if ("class", "gas_cylinder") in o.pairs)
    d = kb.ask({}, "slot", object=oid, reasoner="cooccur")
    assert d.object_id == oid and abs(sum(p for _, p in d) - 1) < 1e-9
    found = kb.find({"class": "gas_cylinder"}, reasoner="cooccur", top_k=3)
    assert found and set(found[0].place) == {"zone", "slot"}
    assert found[0].place["slot"] in SLOTS[found[0].place["zone"]] or found[0].place_probability < 1


def test_the_planner_orders_zones_and_slots(kb):
    site = home_from_dict(SITE)
    hits = kb.search({"class": "gas_cylinder"}, reasoner="bayes", top_k=None)
    probs = {h.values: h.probability for h in hits}
    plan = plan_search(site, probs, exact_limit=8)
    assert set(plan.order[:4]) >= {("hazmat_cage", s) for s in ("in_flammables_cabinet", "on_spill_pallet")}
    # better than visiting the places most probable first
    dist = dict(nx.all_pairs_dijkstra_path_length(site))
    share = dict(zip(plan.order, plan.probabilities))
    by_prob = sorted(plan.order, key=lambda x: -share[x])
    assert plan.expected_cost < expected_cost(by_prob, share, lambda a, b: dist[a][b], "receiving")
    oid = next(o.object_id for o in load_observations() if ("class", "pallet") in o.pairs)
    known = plan_known_object(site, kb, oid, reasoner="cooccur")
    assert len(known.order) == sum(len(s) for s in SITE["furniture"].values())


# ---- language ------------------------------------------------------------------------------------
def test_the_lexicon_reads_warehouse_commands(kb):
    p = CommandParser(kb.schema)
    find = p.parse("where is the pressurized gas cylinder")
    assert find.known == {"hazard": ["pressurised"], "class": ["gas_cylinder"]} and find.targets == ["zone", "slot"]
    from_zone = p.parse("bring me a drum from the hazmat cage")
    assert from_zone.known["zone"] == ["hazmat_cage"] and from_zone.targets == ["slot"]
    place = p.parse("what is in the freezer")
    assert place.known == {"slot": ["in_freezer"]} and place.targets == ["class"]
    assert p.parse("how heavy is the steel drum").targets == ["weight"]
    medium = p.parse("find a medium carton")
    assert medium.known["size"] == ["medium"] and any("could also be weight=medium" in n for n in medium.notes)
    cats = p.parse("find the dangerous goods")
    assert cats.any_of == {"class": ["drum", "gas_cylinder"]}
    assert [u.word for u in p.parse("find the glass cup").unknown] == ["glass", "cup"]


def test_resolve_finds_known_objects_by_words(kb):
    found = resolve(kb, "the pressurised cylinder", top_k=2)
    assert found and kb.ask({}, "class", object=found[0].object_id, reasoner="cooccur").values[0] == "gas_cylinder"


# ---- the CLI and the HTTP service ---------------------------------------------------------------
def test_the_cli_runs_the_warehouse(tmp_path, capsys):
    folder = str(tmp_path / "kb")
    assert main(["import", "--kb", folder, "--schema", "warehouse", str(DATA_FILE)]) == 0
    assert main(["ask", "--kb", folder, "where is the gas cylinder", "--reasoner", "bayes"]) == 0
    out = capsys.readouterr().out
    assert "zone" in out and "hazmat_cage" in out
    assert main(["infer", "--kb", folder, "--reasoner", "cooccur"]) == 0
    assert "answers" in capsys.readouterr().out


def test_the_service_answers_for_the_warehouse(tmp_path):
    folder = tmp_path / "kb"
    with KnowledgeBase("warehouse", path=folder) as k:
        k.import_file(DATA_FILE)
        k.train("cooccur")                      # /find answers with a stored model
    with serve_folder(folder, "--reasoner", "cooccur") as (base, _), httpx.Client(base_url=base, timeout=60) as c:
        hits = c.post("/search", json={"known": {"class": "gas_cylinder"}}).json()["hits"]
        assert set(hits[0]) == {"zone", "slot", "probability"} and hits[0]["zone"] == "hazmat_cage"
        asked = c.post("/ask", json={"command": "where is the gas cylinder"}).json()
        assert asked["roles"] == ["zone", "slot"]
        found = c.post("/find", json={"description": "the gas cylinder"}).json()["objects"]
        assert found and set(found[0]["place"]) == {"zone", "slot"}
