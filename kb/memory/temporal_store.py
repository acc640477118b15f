"""The fitted temporal reasoner of object memory, kept in the KB folder like a stored model.

``DIR/memory/<temporal>-over-<static>/`` holds the temporal reasoner fitted over one static reasoner
(``weights.safetensors`` + ``config.json``, and ``trained_on.json``: the static reasoner, the data
version and how many observations the fit saw). A new process loads it instead of fitting again.
The rates describe how fast places change, which a few new observations hardly move, so the fit
is kept while the KB holds at most ``REFIT_GROWTH`` times the observations it was fitted on, and
redone (and stored) past that; ``linkkb train --reasoner persistence`` fits it afresh at any time.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from linkkb.store import folder as kbfolder

MAX_FIT = 10000          # transitions the temporal reasoner is fitted on (a seeded sample beyond)
REFIT_GROWTH = 1.5
STATE_DIR = "memory"


def model_path(folder: Path, temporal: str, static: str) -> Path:
    return Path(folder) / STATE_DIR / f"{temporal}-over-{static}".replace("/", "_")


def fit(memory: Any, static: Any) -> Any:
    """The temporal reasoner ``memory.temporal_name`` fitted on the memory's histories over ``static``."""
    from linkkb.reasoners.registry import get_reasoner
    from linkkb.reasoners.temporal import training_cursors, transitions

    cursors = training_cursors(list(memory.histories.values()), limit=MAX_FIT)
    temporal = get_reasoner(memory.temporal_name)(memory.schema)
    return temporal.fit_transitions(transitions(memory.schema, cursors, static, memory.long_cache))


def stored(memory: Any, static: Any) -> Any | None:
    """The stored fit over ``static`` if there is one for this schema and not too few observations."""
    from linkkb.ontology import LinkKBError
    from linkkb.reasoners.loading import load_model

    facts = memory.facts
    path = model_path(facts.path, memory.temporal_name, static.name)
    try:
        meta = json.loads((path / kbfolder.TRAINED_ON).read_text())
        if meta.get("static") != static.name or len(memory.observed) > REFIT_GROWTH * max(int(meta["observations"]), 1):
            return None
        return load_model(path, schema=memory.schema)
    except (OSError, ValueError, KeyError, TypeError, LinkKBError):
        return None


def save(memory: Any, static: Any, model: Any) -> Path:
    """Store the fit over ``static`` in the KB folder (atomically, as models are)."""
    from linkkb.facts.rdf import now

    facts = memory.facts
    return kbfolder.save_model_at(model_path(facts.path, memory.temporal_name, static.name), model,
                                  {"reasoner": model.name, "static": static.name, "data_version": facts.data_version,
                                   "observations": len(memory.observed), "trained_at": now(),
                                   "info": getattr(model, "fit_info", {})})


def fitted(memory: Any, static: Any, refit: bool = False) -> Any:
    """Stored (unless ``refit``), else fitted now and stored when the KB has a folder."""
    facts = memory.facts
    model = None if refit or facts.path is None else stored(memory, static)
    if model is None:
        model = fit(memory, static)
        if facts.path is not None:
            try:
                save(memory, static, model)
            except OSError:
                pass                               # a read-only folder: fitted again next time
    return model
