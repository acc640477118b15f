"""``linkkb train --reasoner persistence --kb DIR``: fit object memory's temporal reasoner and keep it.

The temporal reasoner learns from the KB's time-stamped histories over a static reasoner (``--over``;
default: object memory's own, the stored static model, else cooccur). The static model is trained
and stored first when the folder has none; the fit goes to ``DIR/memory/`` with the observation
arrays (:mod:`linkkb.memory.temporal_store`, :mod:`linkkb.facts.observed`), where every later object
ask and ``find`` finds it, in any process.
"""

from __future__ import annotations

import argparse
import time

from linkkb.app.commands.common import note, open_kb, uses_kb


def is_temporal(name: str) -> bool:
    from linkkb.reasoners.registry import get_reasoner

    return getattr(get_reasoner(name), "kind", "static") == "temporal"


def train_temporal(args: argparse.Namespace) -> int:
    from linkkb.memory import temporal_store
    from linkkb.memory.defaults import memory_reasoner, memory_reasoner_name
    from linkkb.memory.objects import memory_of
    from linkkb.ontology import DataFormatError

    if not uses_kb(args) or args.data:
        raise DataFormatError(f"{args.reasoner} learns from a KB's time-stamped histories: give --kb DIR (or "
                              "--store sparql --endpoint URL), not data files")
    t0 = time.perf_counter()
    with open_kb(args, read_only=True, keep_models=True) as kb:
        static = memory_reasoner_name(kb.models, args.over)
        if kb.model_status(static) is None:
            note(f"training {static} on the {len(kb)} observations first (stored: object memory rests on it) ...")
            kb.train(static, seed=args.seed, save=True, progress=not args.no_progress)
        memory = memory_of(kb)
        memory.temporal_name = args.reasoner
        memory.refresh()
        note(f"fitting {args.reasoner} over {static} on the histories of {len(memory.ids)} objects "
             f"({len(memory.observed)} observations) ...")
        model = temporal_store.fitted(memory, kb.reasoner(static), refit=True)
        path = temporal_store.model_path(kb.path, args.reasoner, static)
        memory.kept_answers(memory_reasoner(kb.models, static))      # kept: a new process reads them
    info = getattr(model, "fit_info", {})
    print(f"fitted {args.reasoner} over {static} in {time.perf_counter() - t0:.1f} s -> {path}")
    print(f"transitions {info.get('transitions', 0)}, situation change {info.get('pooled_q_per_hour', 0):.3g} "
          f"per hour, pseudo-counts {info.get('kappa', {})}")
    return 0
