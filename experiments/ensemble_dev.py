"""DEV question: do K networks of different training seeds, averaged at answer time, pay (MRR, NLL, time)?

Each member is the reasoner with its defaults trained with seed ``seed + 1000 i`` on the same split;
the ensemble answers with the mean of the members' probabilities (each member calibrated and mixed
with its experts as it ships). Members are trained once and shared by K = 1, 2, 3 (a cache keyed by
the training rows), so only the first K to run pays for training: the cost of K members is K times the x1 row's seconds.

    .venv/bin/python experiments/ensemble_dev.py --worlds 0,3,6,8 --seeds 0 --base link-ae
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from dev_common import run, table

_CACHE: dict[tuple[str, str, int], Any] = {}


def ensemble_class(base: str, k: int) -> type:
    """A reasoner named ``<base>-x<k>``: the mean of k members of ``base`` (cached across k)."""
    from linkkb.reasoners.base import Reasoner
    from linkkb.reasoners.registry import get_reasoner

    parent = get_reasoner(base)

    class Ensemble(Reasoner):
        name = f"{base}-x{k}"

        @classmethod
        def default_config(cls) -> dict[str, Any]:
            return {}

        def fit(self, train, valid=None, seed=0, progress=False):
            key = hashlib.sha1(b"".join(r.tobytes() for r in train.rows)).hexdigest()
            self.members, secs = [], 0.0
            for i in range(k):
                ck = (base, key, seed + 1000 * i)
                if ck not in _CACHE:
                    _CACHE[ck] = parent(self.schema).fit(train, valid, seed=seed + 1000 * i)
                self.members.append(_CACHE[ck])
                secs += _CACHE[ck].fit_info.get("train_seconds", 0.0)
            self.fit_info = {"train_seconds": secs}
            return self

        def predict(self, queries) -> np.ndarray:
            return np.mean([m.predict(queries) for m in self.members], axis=0)

    return Ensemble


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", default="0,3,6,8")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--base", default="link-ae")
    ap.add_argument("--k", default="1,2,3")
    ap.add_argument("--no-household", action="store_true")
    ap.add_argument("--out", default="experiments/ensemble-dev")
    a = ap.parse_args()
    import dev_common
    from linkkb.reasoners.registry import registry

    ks = [int(x) for x in a.k.split(",")]
    classes = {f"{a.base}-x{k}": ensemble_class(a.base, k) for k in ks}
    orig = dev_common.variant_class
    dev_common.variant_class = lambda name, base, over: classes[name]
    res = run([(n, a.base, {}) for n in classes], [int(s) for s in a.worlds.split(",")],
              [int(s) for s in a.seeds.split(",")], not a.no_household, Path(f"{a.out}-{a.base}.json"))
    text = (f"command: experiments/ensemble_dev.py --worlds {a.worlds} --seeds {a.seeds} --base {a.base}\n"
            "(members are cached: read the x1 row's train s, times k, as the cost of x<k>)\n" + table(res))
    print(text)
    Path(f"{a.out}-{a.base}.txt").write_text(text + "\n")
