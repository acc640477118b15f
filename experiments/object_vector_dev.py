"""Per-object vectors: does LINK-AE learn more when an object's instances share a learned vector?

The ~15 situated instances of a training object share its object-level pairs, and the network uses
them as an object id: it memorises what each training object does instead of what objects of that
kind do (link-ae's pair dropout is the defence the defaults have). A random-effects view suggests
giving that variation a place of its own: every training object gets a learned vector, added to the
query token, so the object's own habits can be explained by its vector and the shared weights are
left with the relation that carries to unseen objects. An unseen object (every test object) gets a
learned "unknown object" vector, and in training an example drops its object's vector for the
unknown one with probability ``object_drop``, so the network also learns to answer without it.

Variants (link-ae's defaults otherwise, its experts and calibration included): ``object_drop``
0.5 and 0.25 against plain link-ae. DEV worlds 0-4 of both constructions (``family`` and
``products``), split seed 0, missing-one, filtered, realistic rank, ratios to ``bayes``.

    .venv/bin/python experiments/object_vector_dev.py --worlds 0-4 --seed 0
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from linkkb.reasoners import configs
from linkkb.reasoners.link_ae import LinkAE, LinkAENet, LinkAENetwork
from linkkb.reasoners.torch_util import candidate_softmax_loss, index_batches, masked_tensors

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dev_common import TestSplit, both_constructions_main  # noqa: E402


@dataclass
class ObjectVectorConfig(configs.LinkAEConfig):
    """link-ae's settings and the probability that a training example hides its object's vector."""

    object_drop: float = 0.5


class ObjectVectorNet(LinkAENet):
    """LINK-AE with one learned vector per training object (row ``n_objects``: the unknown object)."""

    def __init__(self, n_objects: int, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.n_objects = n_objects
        self.object_emb = torch.nn.Embedding(n_objects + 1, self.value_emb.embedding_dim)
        torch.nn.init.zeros_(self.object_emb.weight)
        self.objects: Tensor | None = None        # set for the training forward only

    def forward(self, known: Tensor, target: Tensor, return_attention: bool = False):
        obj = self.objects if self.objects is not None else torch.full_like(target, self.n_objects)
        E_v, E_r = self.value_emb.weight, self.role_emb.weight
        tokens = E_v[:self.V] + E_r[self.value_role]
        x_q = (E_v[self.V] + E_r[target] + self.object_emb(obj))[:, None]
        h, att = self.block(x_q, tokens, known[:, None], extra=x_q, return_attention=return_attention)
        logits = self.fcn(h[:, 0]) @ E_v[:self.V].T
        return logits, (att[:, 0] if att is not None else None)


class ObjectVectorNetwork(LinkAENetwork):
    """LINK-AE's training, with the examples of each training object grouped apart and tagged."""

    Config = ObjectVectorConfig

    def prepare(self, train) -> None:
        ids = train.object_ids.astype(str)
        objects = sorted(set(ids.tolist()))
        parts = [masked_tensors(train.subset(np.flatnonzero(ids == o))) for o in objects]
        self._known = torch.cat([p[0] for p in parts])
        self._target = torch.cat([p[1] for p in parts])
        self._multi_hot = torch.cat([p[2] for p in parts])
        self._objects = torch.cat([torch.full((len(p[1]),), i, dtype=torch.int64) for i, p in enumerate(parts)])
        self.n_objects = len(objects)

    def build(self, cfg: dict[str, Any]) -> ObjectVectorNet:
        return ObjectVectorNet(self.n_objects, self.schema.n_values, self.schema.value_role, self.schema.n_roles,
                               cfg["d_model"], cfg["n_heads"], cfg["d_ff"], cfg["dropout"], bool(cfg["linear"]))

    def batches(self, cfg: dict[str, Any]):
        known, target, multi_hot, objects = self._known, self._target, self._multi_hot, self._objects
        ls, drop, bs, hide = float(cfg["label_smoothing"]), float(cfg["pair_drop"]), int(cfg["batch_size"]), float(cfg["object_drop"])
        role_values = self._role_values

        def loss(net: ObjectVectorNet, idx: Tensor) -> Tensor:
            k = known[idx]
            if drop > 0:
                k = k & (torch.rand(k.shape) >= drop)
            obj = objects[idx]
            net.objects = torch.where(torch.rand(obj.shape) < hide, torch.full_like(obj, net.n_objects), obj)
            try:
                logits, _ = net(k, target[idx])
            finally:
                net.objects = None
            return candidate_softmax_loss(logits, role_values[target[idx]] & ~k, multi_hot[idx], ls)

        return index_batches(len(target), bs), loss, -(-len(target) // bs)


def variant(name: str, object_drop: float) -> type:
    """link-ae composed over the object-vector network, with ``object_drop`` as its default."""
    net = type(f"Net_{name}", (ObjectVectorNetwork,), {})
    return type(name.replace("-", "_"), (LinkAE,), {
        "name": name, "network": net, "Config": ObjectVectorConfig,
        "default_config": classmethod(lambda cls: {**LinkAE.default_config(), "object_drop": object_drop})})


VARIANTS = {"link-ae": LinkAE, "ae-objvec-0.5": variant("ae-objvec-0.5", 0.5),
            "ae-objvec-0.25": variant("ae-objvec-0.25", 0.25)}


def run_world(world: Any, seed: int) -> dict[str, Any]:
    torch.set_num_threads(1)
    split = TestSplit(world, seed)
    out: dict[str, Any] = {"bayes": split.bayes}
    for name, cls in VARIANTS.items():
        t0 = time.perf_counter()
        model = cls(world.schema, threads=1).fit(split.train, split.valid, seed=seed)
        out[name] = {**split.score(model), "train_s": round(time.perf_counter() - t0, 1)}
    return out


def table(res: dict[str, Any]) -> str:
    lines = []
    for gen in ("family", "products"):
        worlds = [w for w in res["worlds"] if res["worlds"][w]["generator"] == gen]
        if not worlds:
            continue
        lines.append(f"{gen}: DEV worlds {', '.join(worlds)}, split seed {res['seed']}; ratios to bayes")
        for name in VARIANTS:
            mrr = [res["worlds"][w][name]["mrr"] / res["worlds"][w]["bayes"]["mrr"] for w in worlds]
            nll = [res["worlds"][w][name]["nll"] / res["worlds"][w]["bayes"]["nll"] for w in worlds]
            secs = [res["worlds"][w][name]["train_s"] for w in worlds]
            lines.append(f"  {name:15s} MRR/b " + " ".join(f"{x:.3f}" for x in mrr)
                         + f"  median {statistics.median(mrr):.3f} | NLL/b median {statistics.median(nll):.3f}"
                         + f" | train {statistics.mean(secs):.0f} s")
    return "\n".join(lines)


if __name__ == "__main__":
    both_constructions_main("object_vector_dev.py", run_world, table, "experiments/object-vector-dev")
