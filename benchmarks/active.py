"""Active perception on the built-in world: sensing by expected information gain per cost
(``kb.next_best_observation``) against a random order and a fixed (cheapest-first) order.

    python benchmarks/active.py [--reasoners bayes,link-ar] [--target room] [--threshold 0.8] [--seed 0]

Protocol: object-level split of the built-in household world (seed ``--seed``); reasoners trained on
the train split. Each test observation is one episode: the robot starts knowing what its camera
gives (class and color) and may run sensing actions, each revealing one role of the object at a cost:
size (depth camera) 0.5, temperature (thermometer) 1, dampness (moisture probe) 1, fullness (look
inside) 1, cleanliness (close inspection) 1.5, weight (lift) 2, material (spectrometer) 3. An action
on a role the object does not have (fullness of a spatula) reveals nothing and still costs. The
episode stops when the reasoner's top probability for the target reaches ``--threshold`` or no
action is left. Reported: episodes reaching the threshold, mean number and cost of actions, mean cost
of the episodes that reached it, and whether the top value at the stop is the true one.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

ACTIONS = {"size": 0.5, "temperature": 1.0, "dampness": 1.0, "fullness": 1.0, "cleanliness": 1.5,
           "weight": 2.0, "material": 3.0}
START_ROLES = ("class", "color")


def run_episode(kb, model, obs, target: str, policy: str, threshold: float, rng: np.random.Generator):
    true = obs.values(target)
    known = [(r, v) for r, v in obs.pairs if r in START_ROLES]
    left = dict(ACTIONS)
    order = sorted(left, key=lambda r: (left[r], r))
    if policy == "random":
        order = list(rng.permutation(order))
    cost, steps = 0.0, 0
    while True:
        d = kb.ask(known, target=target, reasoner=model)
        if d.probs[0] >= threshold or not left:
            return d.probs[0] >= threshold, steps, cost, d.best in true
        if policy == "eig":
            plan = kb.next_best_observation(known, target, left, reasoner=model)
            role = plan.best.role if plan.best is not None and plan.best.gain > 1e-12 else min(left, key=left.get)
        else:
            role = next(r for r in order if r in left)
        cost += left.pop(role)
        steps += 1
        known += [(r, v) for r, v in obs.pairs if r == role]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reasoners", default="bayes,link-ar")
    ap.add_argument("--target", default="room")
    ap.add_argument("--threshold", type=float, default=0.8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=0, help="limit the number of test episodes (0: all)")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(1)
    from linkkb import KnowledgeBase
    from linkkb.ontology import Dataset, Observation, load_schema
    from linkkb.ontology.text import table
    from linkkb.ontology.generators.household import load_observations
    from linkkb.reasoners.registry import create

    schema = load_schema("link")
    data = Dataset.from_observations(schema, load_observations(), name="household")
    train, valid, test = data.split(args.seed)
    episodes = [Observation(tuple(schema.value_name(int(g)) for g in row)) for row in test.rows]
    episodes = [o for o in episodes if o.values(args.target)]
    if args.episodes:
        episodes = episodes[:args.episodes]
    kb = KnowledgeBase(schema)
    rows = []
    for name in args.reasoners.split(","):
        t0 = time.perf_counter()
        model = create(name, schema)
        model.fit(train, valid, seed=args.seed) if name != "bayes" else model.fit(train)
        print(f"({name} trained in {time.perf_counter() - t0:.0f} s)", file=sys.stderr)
        for policy in ("eig", "random", "fixed"):
            rng = np.random.default_rng(args.seed)
            t0 = time.perf_counter()
            res = [run_episode(kb, model, o, args.target, policy, args.threshold, rng) for o in episodes]
            reached = np.array([r[0] for r in res])
            steps = np.array([r[1] for r in res], dtype=float)
            cost = np.array([r[2] for r in res])
            correct = np.array([r[3] for r in res])
            rows.append((name, {"eig": "EIG / cost", "random": "random order", "fixed": "fixed (cheapest first)"}[policy],
                         len(res), f"{100 * reached.mean():.1f}", f"{steps.mean():.2f}", f"{cost.mean():.2f}",
                         f"{cost[reached].mean():.2f}" if reached.any() else "-", f"{100 * correct.mean():.1f}",
                         f"{time.perf_counter() - t0:.0f}"))
    print(f"target {args.target}, stop at P >= {args.threshold}; start knowns {', '.join(START_ROLES)}; "
          f"actions (cost): {', '.join(f'{r} {c:g}' for r, c in ACTIONS.items())}; split seed {args.seed}")
    print(table(rows, ["reasoner", "policy", "episodes", "reached %", "actions", "cost", "cost | reached",
                       "top-1 right %", "s"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
