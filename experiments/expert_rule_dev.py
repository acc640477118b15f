"""How should link-ae / link-ar choose the weight of their latent-class expert? DEV worlds only.

Fits each network once without the expert (``expert=False``) and ``lca`` once, keeps their
probabilities on the validation and test missing-one queries, and then applies each rule for the
mixing weight ``w`` (grid 0..0.8) offline:

    nll     the lowest validation NLL
    score   the highest validation MRR - 0.01 NLL (the score that early-stops the networks)
    guard   the lowest validation NLL among the weights whose validation MRR is not below w = 0's
    margin  the lowest validation NLL, if it is at least 1% below the network's alone (else w = 0)

Prints the unfiltered test MRR / bayes and NLL / bayes of each rule per world, and medians.

    .venv/bin/python experiments/expert_rule_dev.py --worlds 0,1,2,3,4 --household
"""

from __future__ import annotations

import argparse
import statistics
from types import SimpleNamespace

import numpy as np

WEIGHTS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)


def dev_data(worlds: str, household: bool) -> list[tuple[str, tuple]]:
    """(name, (train, valid, test)) of the DEV worlds ``worlds`` ("0,1,2"), household last if asked."""
    from linkkb.ontology.generators.family import generate_world

    data = [(f"world-{s}", generate_world(int(s)).split(seed=0)) for s in worlds.split(",") if s]
    if household:
        from linkkb.io.sources import load_dataset

        data.append(("household", load_dataset().split(0)))
    return data


def prepared(tr, va, te) -> SimpleNamespace:
    """What every rule is scored with: the validation and test missing-one queries (q, true values t,
    candidates c), bayes' test MRR and NLL, and lca's probabilities on both splits (lv, lt)."""
    from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
    from linkkb.reasoners.registry import create

    schema = tr.schema
    qv, tv, _ = missing_one(va)
    qt, tt, _ = missing_one(te)
    cv, ct = candidate_mask(schema, qv), candidate_mask(schema, qt)
    pb = create("bayes", schema).fit(tr, va).predict(qt)
    lca = create("lca", schema).fit(tr, va, seed=0)
    return SimpleNamespace(schema=schema, qv=qv, tv=tv, qt=qt, tt=tt, cv=cv, ct=ct,
                           rb=(1 / realistic_rank(pb, tt, ct)).mean(), nb=nll(pb, tt),
                           lv=lca.predict(qv), lt=lca.predict(qt))


def nll(p: np.ndarray, true: np.ndarray) -> float:
    return float(-np.log(np.maximum(p[np.arange(len(true)), true], 1e-12)).mean())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="0,1,2,3,4,5,6,7,8,9")
    ap.add_argument("--reasoners", default="link-ae,link-ar")
    ap.add_argument("--household", action="store_true")
    ap.add_argument("--show-valid", action="store_true", help="print the validation MRR and NLL of every w")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    from linkkb.reasoners.metrics import realistic_rank
    from linkkb.reasoners.registry import create

    data = dev_data(args.worlds, args.household)
    rules = ("alone", "nll", "score", "guard", "margin")
    out: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for wname, (tr, va, te) in data:
        d = prepared(tr, va, te)
        schema, qv, tv, qt, tt, cv, ct, rb, nb, lv, lt = (d.schema, d.qv, d.tv, d.qt, d.tt, d.cv, d.ct, d.rb, d.nb,
                                                          d.lv, d.lt)

        def mrr(p, true, cand):
            return float((1 / realistic_rank(p, true, cand)).mean())

        for n in args.reasoners.split(","):
            m = create(n, schema, expert=False).fit(tr, va, seed=0)
            mv, mt = m.predict(qv), m.predict(qt)
            val = {w: (mrr((1 - w) * mv + w * lv, tv, cv), nll((1 - w) * mv + w * lv, tv)) for w in WEIGHTS}
            pick = {"alone": 0.0,
                    "nll": min(WEIGHTS, key=lambda w: val[w][1]),
                    "score": max(WEIGHTS, key=lambda w: val[w][0] - 0.01 * val[w][1]),
                    "guard": min((w for w in WEIGHTS if val[w][0] >= val[0.0][0]), key=lambda w: val[w][1])}
            pick["margin"] = pick["nll"] if val[pick["nll"]][1] <= 0.99 * val[0.0][1] else 0.0
            if args.show_valid:
                print(wname, n, "valid MRR / NLL by w:", {w: (round(a, 4), round(b, 4)) for w, (a, b) in val.items()})
            line = [f"{wname:9s} {n:8s}"]
            for r in rules:
                w = pick[r]
                p = (1 - w) * mt + w * lt
                res = (mrr(p, tt, ct) / rb, nll(p, tt) / nb)
                out.setdefault((n, r), []).append(res)
                line.append(f"{r} w={w:.1f} {res[0]:.3f} x{res[1]:.2f}")
            print(" | ".join(line), flush=True)
    for (n, r), v in out.items():
        worlds = [x for x, (name, _) in zip(v, data) if name != "household"]
        if worlds:
            print(f"{n:8s} {r:6s} median MRR/bayes {statistics.median(x[0] for x in worlds):.3f} "
                  f"mean {np.mean([x[0] for x in worlds]):.4f} min {min(x[0] for x in worlds):.3f} "
                  f"median NLL/bayes {statistics.median(x[1] for x in worlds):.3f}")


if __name__ == "__main__":
    main()
