"""linkkb's own reasoners, registered through the ``linkkb.reasoners`` entry point like any plugin.

Each module is imported on its own, so one that fails (say torch is missing) is reported and skipped
while the others still register.
"""

from __future__ import annotations

import importlib

from .hookspec import hookimpl

MODULES = {
    "linkkb.reasoners.simple": ["CoOccur", "Prior", "Random"],
    "linkkb.reasoners.bayes": ["Bayes"],
    "linkkb.reasoners.tucker": ["TuckER", "TuckERPlus"],
    "linkkb.reasoners.logreg": ["LogReg"],
    "linkkb.reasoners.link_ae": ["LinkAE"],
    "linkkb.reasoners.link_ar": ["LinkAR"],
}

FAILED: dict[str, str] = {}


@hookimpl
def linkkb_reasoners() -> list:
    """Import each built-in module on its own; the ones that fail are reported through ``FAILED``
    (module -> error), which the registry reads right after this call."""
    FAILED.clear()
    classes = []
    for module, names in MODULES.items():
        try:
            mod = importlib.import_module(module)
            classes.extend(getattr(mod, n) for n in names)
        except Exception as e:  # any failure of one module (not only ImportError) skips only it
            FAILED[module] = f"{type(e).__name__}: {e}"
    return classes
