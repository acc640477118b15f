"""DEV only: per-role vs global vs no temperature, from ONE fit per world (test NLL/bayes, ECE)."""
import sys, statistics
import numpy as np, torch
torch.set_num_threads(1)
from linkkb.ontology.generators.family import generate_world
from linkkb.reasoners.metrics import candidate_mask, missing_one, realistic_rank
from linkkb.reasoners.registry import create
from linkkb.reasoners.torch_util import known_mask, missing_one_eval
from linkkb.reasoners.training import fit_temperature
sys.path.insert(0, "benchmarks")  # run from the repository root
from dev_worlds import ece
seeds = [int(s) for s in sys.argv[1].split(",")]
if any(s >= 100 for s in seeds):
    raise SystemExit("DEV worlds only (seeds 0-9); TEST figures come from benchmarks/worlds.py")
name = sys.argv[2]
rows = {k: [] for k in ("role", "global", "none", "shrink")}
for s in seeds:
    tr, va, te = generate_world(s).split(seed=0)
    sch = tr.schema
    qt, tt, _ = missing_one(te); ct = candidate_mask(sch, qt)
    pb = create("bayes", sch).fit(tr, va, seed=0).predict(qt)
    nb = -np.log(np.maximum(pb[np.arange(len(tt)), tt], 1e-12)).mean()
    m = create(name, sch).fit(tr, va, seed=0)
    ev = missing_one_eval(sch, va)
    kv, tv = known_mask(ev.queries.known, sch.n_values), torch.from_numpy(ev.queries.target)
    T_role = m.calibrate(ev, kv, tv, "role")[0]          # per role, not shrunk (as fit did before)
    T_glob, _ = m.calibrate(ev, kv, tv, "global")[:2]
    g = float(T_glob[0])
    # shrink each role's log T toward the global one by its number of validation OBJECTS (k = 10)
    n_obj = len(set(va.object_ids.tolist()))
    lam = n_obj / (n_obj + 10.0)
    T_shr = np.exp(lam * np.log(T_role) + (1 - lam) * np.log(g))
    line = [f"world-{s} valid objects {n_obj}"]
    for k, T in (("role", T_role), ("global", T_glob), ("none", np.ones_like(T_role)), ("shrink", T_shr)):
        m.temperature = np.asarray(T, dtype=np.float64)
        p = m.predict(qt)
        nll = -np.log(np.maximum(p[np.arange(len(tt)), tt], 1e-12)).mean()
        e = ece(np.where(ct, p, 0), tt)
        mrr = (1.0 / realistic_rank(p, tt, ct)).mean()
        rows[k].append((nll / nb, e, mrr))
        line.append(f"{k} nll x{nll/nb:.3f} ece {e:.3f}")
    print(" | ".join(line), f"T_glob {g:.2f}", flush=True)
for k, v in rows.items():
    print(f"{name} {k:7s} median NLL/bayes {statistics.median([x[0] for x in v]):.3f} median ECE {statistics.median([x[1] for x in v]):.3f} mean ECE {np.mean([x[1] for x in v]):.3f}")
