"""The ECE that the exact posterior itself shows on a world family's test splits; prints a table.

Expected calibration error (top-1, 10 equal-width bins) is estimated from a finite test split, and
the estimate is biased upward: a bin whose true accuracy is 0.7 shows some |0.7 - observed| by chance.
Queries of one object share its hidden subtype and its class's tables, so they are not independent,
and a test split of a dozen objects measures a calibrated answer as miscalibrated by more than the
query count suggests. This script measures that floor for the TEST targets ("ECE <= 3%, median"):

- ``split``: ``bayes``' ECE on the split's missing-one test queries (what ``benchmarks/worlds.py``
  prints for it);
- ``fresh``: bayes' ECE on ``--draws`` new test sets drawn from the world's own network, each with as
  many objects per class as the split's test part holds on average (median, 10th / 90th percentile);
- ``independent``: the ECE of answers right with exactly their confidence, drawn independently per
  query (the floor if queries were independent), with the split's bayes confidences;
- ``single``: the same three on the single-valued targets only, where bayes is the exact posterior of
  the hidden value (for a multi-valued target it ranks values by presence, see docs/worlds.md).

Then, over the family, the median of each column and, per fresh draw, the family median: in what share
of the draws does the exact posterior's family-median ECE reach ``--target`` (default 0.03)?

    .venv/bin/python benchmarks/ece_floor.py --family test
    .venv/bin/python benchmarks/ece_floor.py --family dev --draws 10 --worlds 0-4
"""

from __future__ import annotations

import argparse

import numpy as np


def top1_answers(model, test) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """bayes' top-1 (confidence, correct) on ``test``'s missing-one queries, and which queries have a
    single-valued target (there bayes is the exact posterior of the hidden value)."""
    from linkkb.reasoners.metrics import candidate_mask, missing_one, top1

    schema = model.schema
    queries, true, _ = missing_one(test)
    conf, correct = top1(model.predict(queries), true, candidate_mask(schema, queries))
    single = ~np.array([schema.roles[r].multi_valued for r in schema.value_role[true]], dtype=bool)
    return conf, correct, single


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--family", default="test", choices=["dev", "test"])
    ap.add_argument("--seed", type=int, default=0, help="the object-level split seed (as benchmarks/worlds.py)")
    ap.add_argument("--draws", type=int, default=20, help="fresh test sets per world")
    ap.add_argument("--target", type=float, default=0.03)
    ap.add_argument("--worlds", default="", help="a subset of the family's seeds, e.g. 100-104 (say so when quoting)")
    args = ap.parse_args(argv)

    from tqdm import tqdm

    from linkkb.ontology import Dataset
    from linkkb.ontology.text import table
    from linkkb.ontology.generators.family import family_seeds, generate_world
    from linkkb.reasoners.evaluation import parse_seeds
    from linkkb.reasoners.metrics import ece
    from linkkb.reasoners.registry import create

    seeds = family_seeds(args.family)
    if args.worlds:
        seeds = tuple(s for s in seeds if s in set(parse_seeds(args.worlds)))
    rng = np.random.default_rng([args.seed, 0xECE])
    rows, fresh_all = [], {False: [], True: []}
    for s in tqdm(seeds, desc="worlds", leave=False):
        world = generate_world(s)
        train, valid, test = world.split(seed=args.seed)
        bayes = create("bayes", train.schema).fit(train, valid)
        n_test_objects = len(set(test.object_ids.tolist()))
        per_class = max(1, round(n_test_objects / world.shape.n_classes))
        split = top1_answers(bayes, test)
        fresh = [top1_answers(bayes, Dataset.from_observations(train.schema, world.sample(
                     np.random.default_rng([s, args.seed, d, 0xF8E5]), per_class, object_offset=10**6)))
                 for d in range(args.draws)]
        row = [world.name, n_test_objects]
        for single in (False, True):
            def ece_of(answers):
                conf, correct, keep = answers
                return ece(conf[keep], correct[keep]) if single else ece(conf, correct)
            fresh_ece = [ece_of(f) for f in fresh]
            conf = split[0][split[2]] if single else split[0]
            indep = [ece(conf, rng.random(len(conf)) < conf) for _ in range(200)]
            fresh_all[single].append(fresh_ece)
            row += [ece_of(split), float(np.median(fresh_ece)), float(np.quantile(fresh_ece, 0.1)),
                    float(np.quantile(fresh_ece, 0.9)), float(np.median(indep))]
        rows.append(row)

    print(f"ECE (top-1, 10 bins) of the exact posterior (bayes); {args.family} family, split seed {args.seed}, "
          f"{args.draws} fresh test sets per world\n")
    head = ["world", "test objects"] + [f"{p}{c} %" for p in ("all ", "single ")
                                        for c in ("split", "fresh median", "fresh p10", "fresh p90", "independent")]
    median = ["median", ""] + [float(np.median([r[i] for r in rows])) for i in range(2, len(head))]
    print(table([r[:2] + [100 * v for v in r[2:]] for r in rows] + [median[:2] + [100 * v for v in median[2:]]],
                head, floatfmt=".1f"))
    for single in (False, True):
        fam = np.median(np.array(fresh_all[single]), axis=0)          # per draw: the median over worlds
        print(f"\n{'single-valued' if single else 'all'} targets, fresh test sets: the exact posterior's family-median "
              f"ECE is {100 * np.median(fam):.1f}% (p10 {100 * np.quantile(fam, 0.1):.1f}%, "
              f"p90 {100 * np.quantile(fam, 0.9):.1f}%); <= {100 * args.target:.0f}% in "
              f"{int(np.sum(fam <= args.target))} of {len(fam)} draws")


if __name__ == "__main__":
    main()
