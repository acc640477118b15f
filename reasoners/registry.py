"""Look reasoners up by name, PyKEEN-style, from every plugin that registered through pluggy.

Plugins are found through the entry-point group ``linkkb.reasoners``, loaded by pluggy one
entry-point name at a time, and each plugin's hooks (``linkkb_reasoners`` for static reasoners,
``linkkb_temporal_reasoners`` for temporal ones) are called through pluggy on their own: a plugin
that fails to import, or whose hook raises, is recorded in ``broken()`` with its name and the error
and skipped, while every other reasoner keeps working. (A plain ``pm.hook.linkkb_reasoners()`` call
would stop at the first exception.)

A reasoner that loads fine can still fail later, in ``fit`` or ``predict``. Callers that run several
reasoners (the evaluation harness, ``linkkb ask``, benchmarks) wrap those calls with
:func:`guarded` (or :func:`safe_fit` / :func:`safe_predict`, which also check the ``predict``
contract) and catch :class:`ReasonerFailure`: it names the reasoner, the stage and the original
error, so the caller can report it and go on with the other reasoners::

    for name in names:
        try:
            model = safe_fit(create(name, schema), train, valid, seed=0)
            probs = safe_predict(model, queries)
        except ReasonerFailure as failure:
            print(f"skipped {failure.reasoner}: {failure}")
            continue
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

import numpy as np
import pluggy

from linkkb.ontology import ReasonerError, suggest

from . import hookspec
from .base import Model, Reasoner
from .contract import ATOL, ReasonerFailure, check_answer, checked_predictor, guarded, reasoner_name

__all__ = ["BrokenPlugin", "LazyReasoner", "ReasonerFailure", "ReasonerInfo", "Registry", "available",
           "broken_plugins", "check_prediction", "create", "get_answerer", "get_reasoner", "guarded", "registry",
           "safe_fit", "safe_predict"]


BUILTIN = "linkkb.reasoners.builtin"   # the module of linkkb's own reasoners (also an entry point)
BUILTIN_ENTRY_POINT = "builtin"         # its entry point's name in linkkb's pyproject.toml
#: the hooks a plugin may implement, and the kind of reasoner each contributes
HOOK_KINDS = {"linkkb_reasoners": "static", "linkkb_temporal_reasoners": "temporal"}


def import_target(target: str) -> Any:
    """The object a ``"package.module:Attr"`` declaration names (imports the module)."""
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


@dataclass(frozen=True)
class LazyReasoner:
    """A reasoner declared without importing it: its name, where its class lives
    (``"package.module:Class"``) and what ``linkkb reasoners`` shows. A plugin's hook may return
    these instead of classes; the registry imports the module when the reasoner is first used, so
    answering with ``cooccur`` never imports the torch reasoners."""

    name: str
    target: str
    description: str = ""
    version: str = ""           # empty: the class's own version, else the distribution's
    answerer: str = ""          # "package.module:Class" of a numpy answerer of the stored model (optional)

    def load(self) -> type:
        cls = import_target(self.target)
        if getattr(cls, "name", None) != self.name:
            raise ReasonerError(f"{self.target} is named {getattr(cls, 'name', None)!r}, "
                                f"but was declared as {self.name!r}")
        return cls


@dataclass(frozen=True)
class ReasonerInfo:
    """What ``linkkb reasoners`` lists for one reasoner. ``cls`` is None while the reasoner is
    declared but not imported yet (see :class:`LazyReasoner`)."""

    name: str
    declared: str               # the reasoner's own version; "" = its distribution's (read when asked)
    package: str
    description: str
    cls: type | None
    kind: str = "static"        # "static" (a Reasoner) or "temporal" (linkkb.reasoners.temporal)
    fallback: str = "?"         # when the distribution has no version

    @property
    def version(self) -> str:
        """The declared version, else the distribution's (reading it costs a metadata look-up,
        so answering never pays for it)."""
        return self.declared or _dist_version(self.package, self.fallback)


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
        self._lazy: dict[str, LazyReasoner] = {}       # declared, not imported yet
        self._answerers: dict[str, str] = {}           # name -> "module:Class" of its numpy answerer
        self._failed_names: set[str] = set()            # declared, but their import failed
        self._broken: list[BrokenPlugin] = []
        self._loaded = False
        self._builtins = False

    def _add_plugin(self, plugin: object, name: str, package: str) -> None:
        try:
            self.pm.register(plugin, name=name)
        except ValueError:          # already registered (same module listed twice)
            return
        self._collect(plugin, name, package)

    def _collect(self, plugin: object, name: str, package: str) -> None:
        """Call a registered plugin's hooks through pluggy, this plugin's implementations alone (a
        plain ``pm.hook.linkkb_reasoners()`` would stop at the first plugin that raises)."""
        others = [p for p in self.pm.get_plugins() if p is not plugin]
        for hook, kind in HOOK_KINDS.items():
            try:
                answers = self.pm.subset_hook_caller(hook, remove_plugins=others)()
            except Exception as e:  # isolate: a broken plugin must not take the others down
                self._broken.append(BrokenPlugin(name, package, f"{type(e).__name__}: {e}"))
                continue
            for cls in (c for answer in answers for c in (answer or [])):
                try:                # and one bad class must not take its siblings down
                    self._add_class(cls, package, kind)
                except Exception as e:
                    label = getattr(cls, "name", "") or getattr(cls, "__name__", repr(cls))
                    self._broken.append(BrokenPlugin(f"{name}:{label}", package, f"{type(e).__name__}: {e}"))
        # a plugin that loads several modules on its own may report the ones that failed
        for module, error in getattr(plugin, "FAILED", {}).items():
            self._broken.append(BrokenPlugin(f"{name}:{module}", package, error))

    def _add_class(self, cls: "type | LazyReasoner", package: str, kind: str = "static") -> None:
        if isinstance(cls, LazyReasoner):
            self._check_free(cls.name, None)
            self._lazy[cls.name] = cls
            if cls.answerer:
                self._answerers[cls.name] = cls.answerer
            self._reasoners[cls.name] = ReasonerInfo(cls.name, cls.version or "", package, cls.description,
                                                     None, kind)
            return
        _check_kind(cls, kind, repr(cls))
        self._check_free(cls.name, cls)
        self._reasoners[cls.name] = self._info(cls, package)

    def _check_free(self, name: str, cls: type | None) -> None:
        taken = self._reasoners.get(name)
        if taken is not None and (cls is None or taken.cls is not cls):
            raise ReasonerError(f"reasoner name {name!r} is already taken by {taken.package}")

    @staticmethod
    def _info(cls: type, package: str) -> ReasonerInfo:
        return ReasonerInfo(cls.name, _version(cls), package,
                            (cls.description or cls.__doc__ or "").strip().split("\n")[0], cls, cls.kind,
                            str(cls.version))

    def _resolve(self, name: str) -> bool:
        """Import a declared reasoner's class; on failure record it as broken and forget the name."""
        lazy = self._lazy.pop(name, None)
        if lazy is None:
            return name in self._reasoners
        package, kind = self._reasoners[name].package, self._reasoners[name].kind
        try:
            cls = lazy.load()
            _check_kind(cls, kind, lazy.target)
        except Exception as e:      # isolate: e.g. torch missing removes only the torch reasoners
            del self._reasoners[name]
            self._failed_names.add(name)
            self._broken.append(BrokenPlugin(f"{package}:{name}", package, f"{type(e).__name__}: {e}"))
            return False
        self._reasoners[name] = self._info(cls, package)
        return True

    def _load_builtins(self) -> None:
        """linkkb's own reasoners (once): first, under their entry point's name, so a plugin cannot
        take a built-in name by coming earlier on sys.path. A built-in name is then known without
        reading every installed distribution's entry points (what a plugin may add comes later)."""
        if not self._builtins:
            self._builtins = True
            self._add_plugin(importlib.import_module(BUILTIN), BUILTIN_ENTRY_POINT, "linkkb")

    def load(self) -> None:
        """Find and load every plugin (once)."""
        self._load_builtins()
        if self._loaded:
            return
        self._loaded = True
        # every other entry point, loaded by pluggy
        for ep_name, eps in _entry_points().items():
            seen = len(self.pm.list_plugin_distinfo())
            try:            # one name at a time, so a plugin that fails to import removes only itself
                self.pm.load_setuptools_entrypoints(hookspec.ENTRY_POINT_GROUP, name=ep_name)
            except Exception as e:
                loaded = {_dist_name(d) for _, d in self.pm.list_plugin_distinfo()[seen:]}
                package = next((p for p in eps if p not in loaded), "?")
                self._broken.append(BrokenPlugin(f"{package}:{ep_name}", package, f"{type(e).__name__}: {e}"))
            for plugin, dist in self.pm.list_plugin_distinfo()[seen:]:
                self._collect(plugin, f"{_dist_name(dist)}:{ep_name}", _dist_name(dist))
            owner = self.pm.get_plugin(ep_name)
            owner_package = next((_dist_name(d) for p, d in self.pm.list_plugin_distinfo() if p is owner),
                                 "linkkb" if ep_name == BUILTIN_ENTRY_POINT else "?")
            for package in eps:     # pluggy keys plugins by entry-point name: a second one is not loaded
                if package != owner_package and owner is not None:
                    self._broken.append(BrokenPlugin(
                        f"{package}:{ep_name}", package, f"its entry point name {ep_name!r} is taken by "
                        f"{owner_package}; give the entry point another name"))

    def register(self, plugin: object, name: str | None = None, package: str = "local") -> None:
        """Register a plugin object by hand (scripts, notebooks); entry points are the normal way."""
        self.load()
        self._add_plugin(plugin, name or getattr(plugin, "__name__", repr(plugin)), package)

    def get(self, name: str, kind: str | None = None) -> type[Reasoner]:
        """The class of reasoner ``name``, importing its module if it was only declared. With
        ``kind`` ("static", "temporal") a reasoner of the other kind is refused, saying what it is."""
        if not isinstance(name, str):
            raise ReasonerError(f"a reasoner name must be a string, not {name!r} "
                                f"(available: {', '.join(sorted(self.names()))})")
        self._load_builtins()
        if name not in self._reasoners:
            self.load()
        if not self._resolve(name):
            failed = [b for b in self._broken if b.name.endswith(f":{name}") and b.package]
            if failed and name in self._failed_names:
                raise ReasonerError(f"reasoner {name!r} cannot be loaded: {failed[-1].error}")
            broken = [b for b in self._broken if name in b.name]
            if broken:              # the entry point named like the reasoner failed: say that, not "unknown"
                raise ReasonerError(f"reasoner {name!r} cannot be used: its plugin {broken[0].name} failed to "
                                    f"load: {broken[0].error}")
            others = [b.name for b in self._broken]
            hint = f" (plugins that failed to load: {', '.join(others)})" if others else ""
            near = suggest(name, self._reasoners)
            dym = f"; did you mean {' or '.join(map(repr, near))}?" if near else ""
            raise ReasonerError(f"unknown reasoner {name!r}{hint}{dym} "
                                f"(available: {', '.join(sorted(self._reasoners))})")
        info = self._reasoners[name]
        if kind is not None and info.kind != kind:
            what = {"temporal": "it learns from the KB's time-stamped object histories and answers about a known "
                                "object (ask with object=ID, linkkb ask --object ID)",
                    "static": "it answers queries from a static data set"}.get(info.kind, "")
            usable = ", ".join(sorted(n for n, i in self._reasoners.items() if i.kind == kind))
            raise ReasonerError(f"{name!r} is a {info.kind} reasoner, not a {kind} one: {what}; "
                                f"the {kind} reasoners are {usable}")
        return info.cls  # type: ignore[return-value]

    def answerer(self, name: str) -> "type[Reasoner] | None":
        """The numpy answerer of reasoner ``name``'s stored models, or None when it has none.

        A lazy declaration names it (``LazyReasoner.answerer``, from the reasoner's card), so answering
        never imports the reasoner's own module (torch); an eagerly registered class names it in its
        ``numpy_answerer`` (``"module:Class"``, or the class itself)."""
        self._load_builtins()
        if name not in self._reasoners:
            self.load()
        target = self._answerers.get(name)
        info = self._reasoners.get(name)
        if not target and info is not None and info.cls is not None:
            target = getattr(info.cls, "numpy_answerer", "") or ""
            if isinstance(target, type):
                return target
        if target:
            try:
                return import_target(target)
            except Exception as e:
                raise ReasonerError(f"the numpy answerer {target} of reasoner {name!r} cannot be loaded: "
                                    f"{type(e).__name__}: {e}") from None
        return None

    def kind(self, name: str) -> str | None:
        """``"static"`` or ``"temporal"`` as declared, without importing the reasoner; None if unknown."""
        self._load_builtins()
        if name not in self._reasoners:
            self.load()
        info = self._reasoners.get(name)
        return info.kind if info is not None else None

    def names(self) -> list[str]:
        """Every registered name, without importing any declared reasoner."""
        self.load()
        return sorted(self._reasoners)

    def infos(self) -> list[ReasonerInfo]:
        """Every reasoner that loads (this imports every declared reasoner's module)."""
        self.load()
        for name in list(self._lazy):
            self._resolve(name)
        return sorted(self._reasoners.values(), key=lambda i: i.name)

    def broken(self) -> list[BrokenPlugin]:
        """Plugins and reasoners that failed to load (imports every declared reasoner to know)."""
        self.infos()
        return list(self._broken)


def _entry_points() -> dict[str, list[str]]:
    """Entry-point name -> the distributions declaring it, in the order importlib.metadata finds them."""
    import importlib.metadata as md

    out: dict[str, list[str]] = {}
    for ep in md.entry_points(group=hookspec.ENTRY_POINT_GROUP):
        package = ep.dist.name if ep.dist is not None else "?"
        if ep.value == BUILTIN and ep.name == BUILTIN_ENTRY_POINT:
            continue
        out.setdefault(ep.name, []).append(package)
    return out


def _dist_name(dist: Any) -> str:
    return getattr(dist, "project_name", None) or getattr(dist, "name", None) or "?"


def _check_kind(cls: Any, kind: str, what: str) -> None:
    """``cls`` is a named reasoner class of ``kind`` (the hook that contributed it says which)."""
    if not (isinstance(cls, type) and issubclass(cls, Model) and cls.name):
        raise ReasonerError(f"{what} is not a Reasoner subclass with a name")
    if cls.kind != kind:
        hook = next(h for h, k in HOOK_KINDS.items() if k == cls.kind) if cls.kind in HOOK_KINDS.values() else "?"
        raise ReasonerError(f"{what} is a {cls.kind} reasoner; return it from the hook {hook}")
    if kind == "static" and not issubclass(cls, Reasoner):
        raise ReasonerError(f"{what} is not a Reasoner subclass with a name")


def _version(cls: type) -> str:
    """The class's own ``version`` if it sets one, else "" (its distribution's version)."""
    if any("version" in vars(k) for k in cls.__mro__ if k not in (Model, Reasoner) and issubclass(k, Model)):
        return str(cls.version)
    return ""


def _dist_version(package: str, default: str) -> str:
    """A distribution's version (read from its metadata files)."""
    import importlib.metadata as md

    try:
        return md.version(package)
    except (md.PackageNotFoundError, ValueError):
        return default


_REGISTRY = Registry()


def registry() -> Registry:
    """The process-wide registry."""
    return _REGISTRY


def get_reasoner(name: str, kind: str | None = None) -> type[Reasoner]:
    """The reasoner class registered under ``name`` (suggests the nearest names when unknown);
    ``kind="static"`` / ``"temporal"`` refuses one of the other kind (see :meth:`Registry.get`)."""
    return _REGISTRY.get(name, kind)


def reasoner_kind(name: str) -> str | None:
    """What kind reasoner ``name`` is (``Registry.kind``), without importing it."""
    return registry().kind(name)


def get_answerer(name: str) -> "type[Reasoner] | None":
    """The numpy answerer declared for reasoner ``name`` (None: its own class answers)."""
    return _REGISTRY.answerer(name)


def available() -> list[ReasonerInfo]:
    """Every loaded reasoner: name, version, providing package, description."""
    return _REGISTRY.infos()


def broken_plugins() -> list[BrokenPlugin]:
    """Plugins that failed to load, with their errors."""
    return _REGISTRY.broken()


def create(name: str, schema, **config) -> Reasoner:
    """A new, untrained reasoner by name."""
    return get_reasoner(name)(schema, **config)


# ---- failure isolation for fit and predict (the contract itself: linkkb.reasoners.contract) ---------

def check_prediction(model: Reasoner, queries, probs: Any, atol: float = ATOL) -> np.ndarray:
    """``probs`` as an array if it keeps the ``predict`` contract for ``queries`` (shape (n, V),
    finite, non-negative, zero outside each query's candidates, rows summing to one), else
    :class:`ReasonerFailure`."""
    return check_answer(reasoner_name(model), probs, queries, model.schema, atol)


def safe_fit(model: Reasoner, train, valid=None, seed: int = 0, progress: bool = False) -> Reasoner:
    """``model.fit(...)`` under :func:`guarded`; returns the model."""
    guarded(model.name, model.fit, train, valid, seed=seed, progress=progress, stage="fit")
    return model


def safe_predict(model: Reasoner, queries) -> np.ndarray:
    """``model.predict(queries)`` under :func:`guarded`, then :func:`check_prediction`."""
    return checked_predictor(model)(queries)
