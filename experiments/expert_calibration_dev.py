"""Calibrate after mixing in the latent-class expert? DEV worlds only.

The networks' temperatures are fitted before the expert is mixed in; the mixture of two models is
not calibrated by construction. For each world this fits the network alone (``expert=False``) and
``lca``, picks the weight as link-ae / link-ar do (lowest validation NLL, kept if >= 0.5% below the
network's own), and compares on the test split:

    mix        (1 - w) p_net + w p_lca
    mix+T      the mixture's log-probabilities divided by one temperature fitted on validation
    mix+Trole  one temperature per target role, shrunk toward the global one (as the networks do)

    .venv/bin/python experiments/expert_calibration_dev.py --worlds 0,1,2,3,4 --household
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

def ece(p: np.ndarray, true: np.ndarray) -> float:
    """ECE of the top-1 answers (``linkkb.reasoners.metrics.ece``, the one implementation)."""
    from linkkb.reasoners.metrics import ece as top1_ece

    return top1_ece(p.max(1), p.argmax(1) == true)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="0,1,2,3,4,5,6,7,8,9")
    ap.add_argument("--reasoners", default="link-ae,link-ar")
    ap.add_argument("--household", action="store_true")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    from expert_rule_dev import WEIGHTS, dev_data, nll, prepared     # this folder: the shared DEV setup
    from linkkb.reasoners.metrics import realistic_rank
    from linkkb.reasoners.registry import create
    from linkkb.reasoners.training import fit_role_temperatures, fit_temperature

    data = dev_data(args.worlds, args.household)
    out: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
    for wname, (tr, va, te) in data:
        d = prepared(tr, va, te)
        schema, qv, tv, qt, tt, cv, ct, rb, nb, lv, lt = (d.schema, d.qv, d.tv, d.qt, d.tt, d.cv, d.ct, d.rb, d.nb,
                                                          d.lv, d.lt)
        n_obj = len(set(va.object_ids.tolist()))

        def scaled(p, cand, temps):
            z = np.where(cand, np.log(np.maximum(p, 1e-300)) / temps[:, None], -np.inf)
            e = np.exp(z - z.max(1, keepdims=True))
            return e / e.sum(1, keepdims=True)

        for n in args.reasoners.split(","):
            m = create(n, schema, expert=False).fit(tr, va, seed=0)
            mv, mt = m.predict(qv), m.predict(qt)
            val = {w: nll((1 - w) * mv + w * lv, tv) for w in WEIGHTS}
            w = min(WEIGHTS, key=lambda x: val[x])
            w = w if val[w] <= 0.995 * val[0.0] else 0.0
            pv, pt = (1 - w) * mv + w * lv, (1 - w) * mt + w * lt
            logv = torch.from_numpy(np.log(np.maximum(pv, 1e-300)))
            cvt, tvt = torch.from_numpy(cv), torch.from_numpy(tv)
            t_glob, nll_t, nll_1 = fit_temperature(logv, cvt, tvt)
            t_glob = t_glob if nll_t < nll_1 else 1.0
            t_role, _, _ = fit_role_temperatures(logv, cvt, tvt, torch.from_numpy(schema.value_role[tv]),
                                                 schema.n_roles, n_objects=n_obj)
            role_t = schema.value_role[tt]
            variants = {"mix": pt, "mix+T": scaled(pt, ct, np.full(len(tt), t_glob)),
                        "mix+Trole": scaled(pt, ct, t_role[role_t])}
            line = [f"{wname:9s} {n:8s} w={w:.1f} T={t_glob:.2f}"]
            for v, p in variants.items():
                res = (float((1 / realistic_rank(p, tt, ct)).mean() / rb), nll(p, tt) / nb, ece(p, tt))
                out.setdefault((n, v), []).append(res)
                line.append(f"{v} {res[0]:.3f} x{res[1]:.3f} ece {res[2]:.3f}")
            print(" | ".join(line), flush=True)
    names = [d[0] for d in data]
    for (n, v), rows in out.items():
        worlds = [r for r, name in zip(rows, names) if name != "household"]
        if worlds:
            print(f"{n:8s} {v:10s} median MRR/bayes {statistics.median(r[0] for r in worlds):.3f} "
                  f"NLL/bayes {statistics.median(r[1] for r in worlds):.3f} ECE {statistics.median(r[2] for r in worlds):.3f}")


if __name__ == "__main__":
    main()
