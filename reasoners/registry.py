"""Look reasoners up by name, PyKEEN-style, from every plugin that registered through pluggy.

Plugins are found through the entry-point group ``linkkb.reasoners``. Each plugin is loaded and
called in isolation: a plugin that fails to import, or whose hook raises, is recorded in
``broken()`` with its name and the error and skipped, while every other reasoner keeps working.
(A plain ``pm.hook.linkkb_reasoners()`` call would stop at the first exception.)
"""

from __future__ import annotations

import importlib
import importlib.metadata as md
from dataclasses import dataclass

import pluggy

from linkkb.ontology import ReasonerError, suggest

from . import hookspec
from .base import Reasoner


@dataclass(frozen=True)
class ReasonerInfo:
    """What ``linkkb reasoners`` lists for one reasoner."""

    name: str
    version: str
    package: str
    description: str
    cls: type


@dataclass(frozen=True)
class BrokenPlugin:
    """A plugin that could not be loaded or whose hook failed."""

    name: str
    package: str
    error: str


class Registry:
    """Reasoner classes by name, collected from all plugins."""

    def __init__(self) -> None:
        self.pm = pluggy.PluginManager(hookspec.PROJECT)
        self.pm.add_hookspecs(hookspec)
        self._reasoners: dict[str, ReasonerInfo] = {}
        self._broken: list[BrokenPlugin] = []
        self._loaded = False

    def _add_plugin(self, plugin: object, name: str, package: str) -> None:
        try:
            self.pm.register(plugin, name=name)
        except ValueError:          # already registered (same module listed twice)
            return
        for impl in self.pm.hook.linkkb_reasoners.get_hookimpls():
            if impl.plugin is not plugin:
                continue
            try:
                classes = impl.function() or []
                for cls in classes:
                    self._add_class(cls, package)
            except Exception as e:  # isolate: a broken plugin must not take the others down
                self._broken.append(BrokenPlugin(name, package, f"{type(e).__name__}: {e}"))
        # a plugin that loads several modules on its own may report the ones that failed
        for module, error in getattr(plugin, "FAILED", {}).items():
            self._broken.append(BrokenPlugin(f"{name}:{module}", package, error))

    def _add_class(self, cls: type, package: str) -> None:
        if not (isinstance(cls, type) and issubclass(cls, Reasoner) and cls.name):
            raise ReasonerError(f"{cls!r} is not a Reasoner subclass with a name")
        if cls.name in self._reasoners and self._reasoners[cls.name].cls is not cls:
            raise ReasonerError(f"reasoner name {cls.name!r} is already taken by "
                                f"{self._reasoners[cls.name].package}")
        self._reasoners[cls.name] = ReasonerInfo(cls.name, cls.version, package,
                                                 (cls.description or cls.__doc__ or "").strip().split("\n")[0], cls)

    def load(self) -> None:
        """Find and load every plugin (once)."""
        if self._loaded:
            return
        self._loaded = True
        seen_builtin = False
        for ep in md.entry_points(group=hookspec.ENTRY_POINT_GROUP):
            package = ep.dist.name if ep.dist is not None else "?"
            if ep.value == "linkkb.reasoners.builtin":
                if seen_builtin:
                    continue
                seen_builtin = True
            try:
                plugin = ep.load()
            except Exception as e:
                self._broken.append(BrokenPlugin(ep.name, package, f"{type(e).__name__}: {e}"))
                continue
            self._add_plugin(plugin, f"{package}:{ep.name}", package)
        if not seen_builtin:        # running from a source tree without installed metadata
            self._add_plugin(importlib.import_module("linkkb.reasoners.builtin"), "linkkb:builtin", "linkkb")

    def register(self, plugin: object, name: str | None = None, package: str = "local") -> None:
        """Register a plugin object by hand (scripts, notebooks); entry points are the normal way."""
        self.load()
        self._add_plugin(plugin, name or getattr(plugin, "__name__", repr(plugin)), package)

    def get(self, name: str) -> type[Reasoner]:
        self.load()
        if name not in self._reasoners:
            broken = [b for b in self._broken if name in b.name]
            hint = f" (plugin {broken[0].name} is broken: {broken[0].error})" if broken else ""
            near = suggest(name, self._reasoners)
            dym = f"; did you mean {' or '.join(map(repr, near))}?" if near else ""
            raise ReasonerError(f"unknown reasoner {name!r}{hint}{dym} "
                                f"(available: {', '.join(sorted(self._reasoners))})")
        return self._reasoners[name].cls

    def infos(self) -> list[ReasonerInfo]:
        self.load()
        return sorted(self._reasoners.values(), key=lambda i: i.name)

    def broken(self) -> list[BrokenPlugin]:
        self.load()
        return list(self._broken)


_REGISTRY = Registry()


def registry() -> Registry:
    """The process-wide registry."""
    return _REGISTRY


def get_reasoner(name: str) -> type[Reasoner]:
    """The reasoner class registered under ``name`` (suggests the nearest names when unknown)."""
    return _REGISTRY.get(name)


def available() -> list[ReasonerInfo]:
    """Every loaded reasoner: name, version, providing package, description."""
    return _REGISTRY.infos()


def broken_plugins() -> list[BrokenPlugin]:
    """Plugins that failed to load, with their errors."""
    return _REGISTRY.broken()


def create(name: str, schema, **config) -> Reasoner:
    """A new, untrained reasoner by name."""
    return get_reasoner(name)(schema, **config)
