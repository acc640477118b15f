"""DEV, offline: rules for mixing the experts into a network, on probabilities cached by mix_cache_dev.py.

R0 the default (one weight pair on a 0.1 grid, together <= 0.8, lowest validation NLL, 0.5% margin);
R1 the same grid up to 1 (an expert may replace the network); R3 geometric pooling (weighted log-probs,
renormalised over the candidates); R2 per-role weights, each role's choice shrunk toward R0's by
n / (n + K), n the role's validation queries. Test missing-one: MRR / bayes, NLL / bayes, ECE %.

    MIX_CACHE=/tmp/c .venv/bin/python experiments/mix_rules_dev.py 0,1,2,3,4,5,6,7,8,9,household link-ar
"""
import sys, statistics as st
import numpy as np
from linkkb.reasoners.metrics import realistic_rank, ece, top1
from mix_dev_common import CACHE as C, arith, grid, nll
worlds = sys.argv[1].split(","); net = sys.argv[2]
def geo(m, l, g, w, ct):
    z = (1-w[0]-w[1])*np.log(np.maximum(m,1e-12)) + w[0]*np.log(np.maximum(l,1e-12)) + w[1]*np.log(np.maximum(g,1e-12))
    z = np.where(ct, z, -np.inf); z -= z.max(1, keepdims=True); e = np.exp(z); return e / e.sum(1, keepdims=True)
res = {}
for w in worlds:
    b = np.load(f"{C}/{w}-base.npz"); n = np.load(f"{C}/{w}-{net}.npz")
    tv, tt, rv, rt, ct = b["tv"], b["tt"], b["rv"], b["rt"], b["ct"]
    mv, mt, lv, lt, gv, gt, bt = n["mv"], n["mt"], b["lv"], b["lt"], b["gv"], b["gt"], b["bt"]
    # candidate mask for valid: nonzero where any model has mass (all of them cover candidates)
    cv = (mv > 0) | (gv > 0)
    rb = (1/realistic_rank(bt, tt, ct)).mean(); nb = nll(bt, tt)
    def score(pt):
        c, k = top1(pt, tt, ct)
        return ((1/realistic_rank(pt, tt, ct)).mean()/rb, nll(pt, tt)/nb, ece(c, k))
    def pick_global(mx, margin=0.005, comb="a"):
        f = (lambda m,l,g,ww: arith(m,l,g,ww)) if comb=="a" else (lambda m,l,g,ww: geo(m,l,g,ww,cv))
        vals = {c: nll(f(mv,lv,gv,c), tv) for c in grid(mx)}
        c = min(vals, key=vals.get)
        return c if vals[c] <= (1-margin)*vals[(0.0,0.0)] else (0.0,0.0)
    out = {}
    out["alone"] = score(mt)
    w0 = pick_global(0.8); out["R0 global<=.8"] = score(arith(mt,lt,gt,w0))
    w1 = pick_global(1.0); out["R1 global<=1"] = score(arith(mt,lt,gt,w1))
    wg = pick_global(0.8, comb="g"); out["R3 geo"] = score(geo(mt,lt,gt,wg,ct))
    # R2 per-role, shrunk toward the global choice: per role choose weights minimizing role valid NLL,
    # then blend weight vectors by n_r/(n_r+K) where n_r is that role's valid queries
    for K in (50, 200):
        pt = np.empty_like(mt)
        for r in np.unique(rt):
            sv, stt = rv == r, rt == r
            if sv.sum() == 0:
                wr = w0
            else:
                vals = {c: nll(arith(mv[sv],lv[sv],gv[sv],c), tv[sv]) for c in grid(0.8)}
                c = min(vals, key=vals.get); a = sv.sum()/(sv.sum()+K)
                wr = (a*c[0]+(1-a)*w0[0], a*c[1]+(1-a)*w0[1])
            pt[stt] = arith(mt[stt], lt[stt], gt[stt], wr)
        out[f"R2 role K{K}"] = score(pt)
    out["logreg"] = score(gt)
    res[w] = out
    print(w, " ".join(f"{k}:{v[0]:.3f}/{v[1]:.2f}/{100*v[2]:.1f}" for k, v in out.items()), "w", w0, w1, wg, flush=True)
keys = list(next(iter(res.values())))
for k in keys:
    v = [res[w][k] for w in worlds if w != "household"]
    below = sum(res[w][k][0] < res[w]["logreg"][0] for w in worlds if w != "household")
    print(f"{k:16s} median MRR/b {st.median(x[0] for x in v):.4f} mean {st.mean(x[0] for x in v):.4f} min {min(x[0] for x in v):.3f} NLL/b {st.median(x[1] for x in v):.3f} ECE {100*st.median(x[2] for x in v):.1f} below-logreg {below}",
          ("household %.3f" % res["household"][k][0]) if "household" in res else "")
