"""The cost of one training step of link-ar and link-ae, against the layer as it was; prints a table.

A training step is forward, backward and the AdamW update of one default-config batch. Two versions of
the shared transformer layer (``torch_util.Block``) run side by side in one process, in alternating
rounds so that the machine's load falls on both alike:

- ``current``: the layer as it is (dropout masks from 64-bit draws split into bytes; LINK-AR's start
  slot folded into the keys, one softmax with an additive -inf bias);
- ``reference``: the layer before that change, kept below (``F.dropout``, whose CPU ``bernoulli_``
  draws one number per element; the start slot as a separate score, concatenated and sliced).

Data: the scale world of ``benchmarks/scale.py`` (the household world's generator, more objects).
Times are the median over rounds of the mean ms per step; the ratio is current / reference.

    .venv/bin/python benchmarks/train_step.py                      # 1 and 2 torch threads
    .venv/bin/python benchmarks/train_step.py --threads 1 --rounds 3
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def reference_layer():
    """``Block.forward_ids`` and ``Block._residual_ff`` as they were (for the side-by-side only)."""
    import torch
    from torch.nn import functional as F

    def residual_ff(self, x_q, y):
        x = self.ln1(x_q + F.dropout(self.o(y), self.dropout, self.training))
        f = self.ff2(F.dropout(F.relu(self.ff1(x)), self.dropout, self.training))
        return self.ln2(x + F.dropout(f, self.dropout, self.training))

    def forward_ids(self, x_q, tokens, key_ids, allowed, extra):
        B, Lq, d = x_q.shape
        H, dh, Lk = self.n_heads, d // self.n_heads, key_ids.shape[1]
        q = self.q(x_q).view(B, Lq, H, dh).transpose(1, 2) * (1.0 / math.sqrt(dh))
        k, v = self.token_kv(tokens)[key_ids].view(B, Lk, 2, H, dh).permute(2, 0, 3, 1, 4)
        kx, vx = self.kv(extra).view(-1, 1, 2, H, dh).permute(2, 0, 3, 1, 4)
        s = (q @ k.transpose(-1, -2)).masked_fill(~allowed[:, None], float("-inf"))
        s_x = q @ kx.transpose(-1, -2)
        att = F.dropout(torch.softmax(torch.cat([s, s_x], -1), dim=-1), self.dropout, self.training)
        y = att[..., :Lk] @ v + att[..., Lk:] * vx
        return residual_ff(self, x_q, y.transpose(1, 2).reshape(B, Lq, d))

    def forward(self, x_q, tokens, visible, extra, return_attention=False):
        B, Lq, d = x_q.shape
        H, dh, V, N = self.n_heads, d // self.n_heads, tokens.shape[0], B * Lq
        q = self.q(x_q).view(N, H, dh).transpose(0, 1) * (1.0 / math.sqrt(dh))
        k_t, v_t = self.token_kv(tokens).view(V, 2, H, dh).permute(1, 2, 0, 3)
        k_x, v_x = self.kv(extra).expand(B, Lq, 2 * d).reshape(N, 2, H, dh).permute(1, 2, 0, 3)
        s_t = (q @ k_t.transpose(-1, -2)).masked_fill(~visible.reshape(1, N, V), float("-inf"))
        att = torch.softmax(torch.cat([s_t, (q * k_x).sum(-1, keepdim=True)], -1), dim=-1)
        a = F.dropout(att, self.dropout, self.training)
        y = (a[..., :V] @ v_t + a[..., V:] * v_x).transpose(0, 1).reshape(B, Lq, d)
        return residual_ff(self, x_q, y), None

    return {"forward_ids": forward_ids, "_residual_ff": residual_ff, "forward": forward}


def step_times(name: str, data, threads: int, rounds: int, steps: int) -> dict[str, float]:
    """Median ms per step of ``name``'s default training step, current vs reference layer."""
    import numpy as np
    import torch

    from linkkb.reasoners import create
    from linkkb.reasoners.torch_util import Block

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    model = create(name, data.schema)
    net = model.build(model.config)
    net.train()
    model.prepare(data)
    batches, loss, _ = model.batches(model.config)
    batch_list = [b for _, b in zip(range(steps + 3), batches(np.random.default_rng(0)))]
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    current = {k: getattr(Block, k) for k in ("forward_ids", "_residual_ff", "forward")}
    versions = {"current": current, "reference": reference_layer()}
    out: dict[str, list[float]] = {v: [] for v in versions}
    try:
        for _ in range(rounds):
            for version, methods in versions.items():
                for k, f in methods.items():
                    setattr(Block, k, f)
                for i, b in enumerate(batch_list):
                    if i == 3:
                        t = time.perf_counter()
                    opt.zero_grad()
                    loss(net, b).backward()
                    opt.step()
                out[version].append(1000 * (time.perf_counter() - t) / (len(batch_list) - 3))
    finally:
        for k, f in current.items():
            setattr(Block, k, f)
    return {v: statistics.median(ts) for v, ts in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reasoners", default="link-ar,link-ae")
    ap.add_argument("--threads", default="1,2", help="torch thread counts, comma-separated")
    ap.add_argument("--observations", type=int, default=8000, help="size of the scale world drawn")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=30, help="timed steps per round")
    args = ap.parse_args()

    from scale import stream_world

    from linkkb.ontology import Dataset, load_schema
    from linkkb.ontology.text import table

    data = Dataset.from_observations(load_schema("link"), stream_world(args.observations), name="scale")
    load = os.getloadavg()[0]
    rows = []
    for name in args.reasoners.split(","):
        for threads in [int(t) for t in args.threads.split(",")]:
            t = step_times(name, data, threads, args.rounds, args.steps)
            rows.append([name, str(threads), f"{t['reference']:.1f}", f"{t['current']:.1f}",
                         f"{t['current'] / t['reference']:.2f}"])
            print(rows[-1], file=sys.stderr, flush=True)
    print(f"benchmarks/train_step.py: {os.cpu_count()} CPUs, load average {load:.1f} at start, "
          f"{os.getloadavg()[0]:.1f} at end; scale world, {args.observations:,} observations, default "
          f"configs; median over {args.rounds} alternating rounds of {args.steps} steps")
    print(table(rows, ["reasoner", "torch threads", "reference ms/step", "current ms/step", "ratio"]))


if __name__ == "__main__":
    main()
