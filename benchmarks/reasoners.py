"""Speed and accuracy of reasoners on the built-in household world; prints a table.

For each reasoner and split seed (object-level 70/15/15 ``Dataset.split(seed)``): training seconds
and epochs (total, and to the selected epoch), single-query latency p50/p90 after warm-up (one
missing-one test query per ``predict`` call), batched throughput (all missing-one test queries in one
call), and the unfiltered missing-one test MRR with its ratio to the ``bayes`` ceiling. Every number
in the first table is the median over seeds (latency: over all timed calls); a second table lists
each seed. Timings depend on the machine's load:
the header prints the torch thread count and the load average; "train cpu s" is the process CPU
time of the fit, which approximates the wall time on an idle machine with that many threads.

    .venv/bin/python benchmarks/reasoners.py                       # link-ae, link-ar; seeds 0-4
    .venv/bin/python benchmarks/reasoners.py --reasoners link-ae,link-ar,cooccur --threads 1 --roles
    .venv/bin/python benchmarks/reasoners.py --reasoners cooccur,link-ar --seeds 0 --threads 2
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np


def per_role_mrr(schema, probs, queries, true) -> dict[str, float]:
    from linkkb.reasoners.metrics import candidate_mask, realistic_rank

    rr = 1.0 / realistic_rank(probs, true, candidate_mask(schema, queries))
    role = schema.value_role[true]
    out = {"all": float(rr.mean())}
    for r in range(schema.n_roles):
        if (role == r).any():
            out[schema.roles[r].name] = float(rr[role == r].mean())
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reasoners", default="link-ae,link-ar")
    ap.add_argument("--seeds", default="0,1,2,3,4", help="split seeds: 0,1,2 or 0-4")
    ap.add_argument("--threads", type=int, default=0,
                    help="torch threads, also the torch reasoners' own \"threads\" config (0: their defaults)")
    ap.add_argument("--single", type=int, default=300, help="timed single-query calls per seed")
    ap.add_argument("--roles", action="store_true", help="also print per-role MRR")
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args()

    import torch

    if args.threads:
        torch.set_num_threads(args.threads)
    from linkkb.reasoners.evaluation import parse_seeds
    from linkkb.reasoners.metrics import missing_one
    from linkkb.reasoners.registry import get_reasoner
    from linkkb.io.sources import load_dataset

    ds = load_dataset()
    schema = ds.schema
    seeds = parse_seeds(args.seeds)
    names = args.reasoners.split(",")
    try:
        bayes_cls = get_reasoner("bayes")
    except Exception:               # the ceiling exists only for the household world
        bayes_cls = None

    splits = {s: ds.split(s) for s in seeds}
    bayes_mrr: dict[int, dict[str, float]] = {}
    if bayes_cls is not None:
        for s, (tr, va, te) in splits.items():
            q, true, _ = missing_one(te)
            bayes_mrr[s] = per_role_mrr(schema, bayes_cls(schema).fit(tr, va, seed=s).predict(q), q, true)

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# household world: {len(ds)} observations; seeds {seeds}; torch {torch.__version__}, "
          f"{torch.get_num_threads()} threads, {os.cpu_count()} cpus, load average {load:.1f}")
    rows = []
    role_rows = []
    seed_rows = []
    for name in names:
        cls = get_reasoner(name)
        fit_s, fit_cpu, fit_best_s, epochs, best, mrr, ratio, qps, lat = [], [], [], [], [], [], [], [], []
        roles_acc: dict[str, list[float]] = {}
        for s in seeds:
            tr, va, te = splits[s]
            q, true, _ = missing_one(te)
            # a torch reasoner sets its own threads while it fits and answers (config "threads", default 1)
            model = cls(schema, threads=args.threads) if args.threads and "threads" in cls.default_config() else cls(schema)
            t0, c0 = time.perf_counter(), time.process_time()
            model.fit(tr, va, seed=s, progress=args.progress)
            fit_s.append(time.perf_counter() - t0)
            fit_cpu.append(time.process_time() - c0)
            info = model.fit_info or {}
            epochs.append(info.get("epochs", 0))
            best.append(info.get("best_epoch", 0))
            if info.get("epochs"):
                fit_best_s.append(fit_s[-1] * info["best_epoch"] / info["epochs"])
            # batched throughput
            model.predict(q)
            runs = []
            for _ in range(3):
                t0 = time.perf_counter()
                probs = model.predict(q)
                runs.append(time.perf_counter() - t0)
            qps.append(len(q) / statistics.median(runs))
            acc = per_role_mrr(schema, probs, q, true)
            mrr.append(acc["all"])
            for k, v in acc.items():
                roles_acc.setdefault(k, []).append(v)
            if s in bayes_mrr:
                ratio.append(acc["all"] / bayes_mrr[s]["all"])
            seed_rows.append([name, str(s), f"{acc['all']:.4f}",
                              f"{bayes_mrr[s]['all']:.4f}" if s in bayes_mrr else "-",
                              f"{ratio[-1]:.3f}" if s in bayes_mrr else "-", f"{fit_s[-1]:.1f}",
                              f"{fit_best_s[-1]:.1f}" if info.get("epochs") else "-",
                              f"{info.get('epochs', 0)}/{info.get('best_epoch', 0)}"])
            # single queries after warm-up
            singles = [q.slice(i, i + 1) for i in range(0, len(q), max(1, len(q) // args.single))][:args.single]
            for one in singles[:20]:
                model.predict(one)
            for one in singles:
                t0 = time.perf_counter()
                model.predict(one)
                lat.append((time.perf_counter() - t0) * 1000)
        med = statistics.median
        rows.append([name, f"{med(fit_s):.1f}", f"{med(fit_cpu):.1f}", f"{med(fit_best_s):.1f}" if fit_best_s else "-",
                     f"{med(epochs):.0f}/{med(best):.0f}", f"{np.percentile(lat, 50):.3f}",
                     f"{np.percentile(lat, 90):.3f}", f"{med(qps):,.0f}", f"{med(mrr):.4f}",
                     f"{med(ratio):.3f}" if ratio else "-"])
        role_rows.append((name, {k: med(v) for k, v in roles_acc.items()}))

    header = ["reasoner", "train s", "train cpu s", "to best s", "epochs/best", "1-query p50 ms", "p90 ms",
              "batched q/s", "MRR", "/ bayes"]
    if bayes_mrr:
        rows.append(["bayes (ceiling)", "-", "-", "-", "-", "-", "-", "-",
                     f"{statistics.median(b['all'] for b in bayes_mrr.values()):.4f}", "1.000"])
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)))
    for r in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths)))
    seed_header = ["reasoner", "seed", "MRR", "bayes MRR", "ratio", "train s", "to best s", "epochs/best"]
    widths = [max(len(str(r[i])) for r in seed_rows + [seed_header]) for i in range(len(seed_header))]
    print("\n# per seed")
    print("  ".join(h.ljust(w) for h, w in zip(seed_header, widths)))
    for r in seed_rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(r, widths)))
    if args.roles:
        role_names = list(role_rows[0][1]) if role_rows else []
        table = role_rows + ([("bayes", {k: statistics.median(b[k] for b in bayes_mrr.values())
                                          for k in bayes_mrr[seeds[0]]})] if bayes_mrr else [])
        print("\n# per-role missing-one MRR (median over seeds)")
        print("role".ljust(18) + "".join(n[:10].rjust(11) for n, _ in table))
        for k in role_names:
            print(k[:18].ljust(18) + "".join(f"{d.get(k, float('nan')):11.3f}" for _, d in table))


if __name__ == "__main__":
    main()
