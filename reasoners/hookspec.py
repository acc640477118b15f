"""Every extension point of linkkb, in one place (pluggy project name ``linkkb``).

A plugin is any module or object with functions marked ``@hookimpl`` whose names match the specs
below. Third-party packages make their plugin module known through the entry-point group
``linkkb.reasoners`` in their ``pyproject.toml``::

    [project.entry-points."linkkb.reasoners"]
    my-reasoner = "my_package.plugin"

linkkb's own reasoners are registered the same way (see ``linkkb.reasoners.builtin``).
``docs/plugins.md`` walks a third-party author through the whole of it, and
``examples/linkkb-example-plugin`` is a complete installable plugin.
"""

from __future__ import annotations

import pluggy

PROJECT = "linkkb"
ENTRY_POINT_GROUP = "linkkb.reasoners"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def linkkb_reasoners() -> list:
    """Return the reasoner classes this plugin contributes.

    An item may also be a :class:`linkkb.reasoners.registry.LazyReasoner` (name, ``"module:Class"``,
    description): the registry then imports that module only when the reasoner is first used, which
    keeps a plugin's heavy imports (torch) out of processes that never use it.

    Each class subclasses :class:`linkkb.reasoners.base.Reasoner`, has a unique ``name`` (what users
    type: ``--reasoner my-reasoner``), a one-line ``description`` and a ``version``. The registry
    calls every plugin's implementation on its own, so an exception here only removes this plugin.
    """


@hookspec
def linkkb_temporal_reasoners() -> list:
    """Return the temporal reasoner classes (or ``LazyReasoner`` declarations) this plugin contributes.

    A temporal reasoner subclasses :class:`linkkb.reasoners.temporal.TemporalReasoner`: it learns
    from the KB's time-stamped object histories (``fit_transitions``) and answers about a known object
    at a time (``predict_transitions``), over a static reasoner's answers. It has no ``fit`` /
    ``predict`` on data sets, so it is registered apart from the static reasoners; object memory
    looks it up by name (default ``persistence``).
    """
