"""``linkkb demo``: the main job on the built-in world, end to end.

Loads the built-in household world into a knowledge base, trains the best reasoner available,
answers example partial queries (class-level to instance-level, a joint room x location query, a
robot's "find a clean glass cup"), writes one answer back as uncertain facts and reads it with SPARQL.
"""

from __future__ import annotations

import argparse
import time

from linkkb.app.commands.common import note, positive_int, seed, table

NAME = "demo"
HELP = "load the built-in world, train the best reasoner, answer example queries"

PREFERENCE = ["link-ar", "link-ae", "tucker-plus", "cooccur", "prior"]

EXAMPLES = [
    ({"class": "cup"}, "location"),
    ({"class": "cup", "material": "glass"}, "location"),
    ({"class": "cup", "material": "glass", "dampness": "wet"}, "location"),
    ({"class": "cup", "material": "glass", "cleanliness": "clean"}, "location"),
    ({"class": "sponge", "room": "kitchen"}, "dampness"),
    ({"class": "cup", "material": "glass"}, "physical_property"),
    ({"class": "pan", "cleanliness": "dirty"}, "location"),
]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reasoner", default=None, help=f"reasoner to train (default: first of {', '.join(PREFERENCE)})")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--top", type=positive_int, default=3)


def run(args: argparse.Namespace) -> int:
    from linkkb.knowledge_base import KnowledgeBase
    from linkkb.reasoners import available
    from linkkb.io.sources import builtin_observations

    names = {i.name for i in available()}
    reasoner = args.reasoner or next(n for n in PREFERENCE if n in names)
    t0 = time.perf_counter()
    kb = KnowledgeBase(schema="link")
    observations = builtin_observations()
    kb.observe(observations)
    note(f"loaded the built-in household world: {len(observations)} observations "
         f"in {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    kb.train(reasoner, seed=args.seed)
    print(f"trained {reasoner} in {time.perf_counter() - t0:.1f} s\n")

    rows = []
    for known, target in EXAMPLES:
        dist = kb.ask(known, target=target, reasoner=reasoner)
        shown = ", ".join(f"{v} {p:.2f}" for v, p in dist.top(args.top))
        rows.append([" ".join(f"{r}={v}" for r, v in known.items()), target, shown])
    print(table(rows, ["known", "target", f"top {args.top} ({reasoner})"]))

    joint = kb.ask({"class": "cup", "cleanliness": "dirty"}, target=["room", "location"], reasoner=reasoner)
    print("\nwhere is a dirty cup?  joint p(room, location | knowns):")
    print(joint.table(5))

    latest = kb.observations(latest=True)[0]
    known = [(r, v) for r, v in latest.pairs if r != "location"]
    kb.ask(known, target="location", reasoner=reasoner, top_k=3, write=True, about=latest.iri)
    rows = kb.sparql(
        "PREFIX lk: <https://w3id.org/linkkb/ontology#> "
        "SELECT ?value ?p ?rank WHERE { GRAPH <urn:linkkb:predicted> { "
        "?pred lk:about <" + latest.iri + "> ; lk:value ?value ; lk:probability ?p ; lk:rank ?rank } } "
        "ORDER BY ?rank")
    print(f"\npredictions written back for {latest.iri} (object {latest.object_id}), read with SPARQL:")
    print(table([[str(r["value"]).rsplit("/", 1)[-1], float(r["p"]), int(r["rank"])] for r in rows],
                ["location", "probability", "rank"]))
    return 0
