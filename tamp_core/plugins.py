"""Plugin discovery and the component registry.

Plugins are distributions with entry points in the group ``tamp_core``; each entry point is a
module implementing :func:`tamp_core.hookspecs.tamp_components`. ``TAMP_PLUGINS=a,b`` loads only
the entry points named there; ``TAMP_DISABLE_PLUGIN_AUTOLOAD=1`` loads none but the built-ins.

Nothing a plugin does can break the registry or other plugins: each entry point is loaded on
its own, in a fixed order (by distribution, then entry point), and each component it returns is
checked (a class, of one role, concrete, with a valid ``name`` and ``Options``). A plugin that
fails to import, declares an incompatible plugin API (:data:`~tamp_core.hookspecs.PLUGIN_API_VERSION`),
returns something other than a list of classes, or returns a bad component is recorded in
:attr:`Registry.broken` by entry point and distribution, and everything else still loads.

Discovery reads metadata only; an entry point is imported when the registry first needs it: a
shipped name imports only the distribution that owns it, anything else all of them (see
:class:`Registry`). A plugin's import, and what it imports, is then paid only by runs that use
it: a planar solve never imports the SAPIEN plugin.

Names: every component can be named ``distribution:name`` (``tamp-grounder-sampling:sampling``).
A bare ``name`` means the component of that name when a single distribution provides it. A
*shipped* name (:data:`PROVIDERS`, and tamp-core's own components) always means the shipped
component: another distribution's component of that name is reachable only by its qualified
name, and the clash is reported, whatever order plugins load in. Two third-party components
with one name are both reachable only by their qualified names.
"""

from __future__ import annotations

import difflib
import inspect
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from traceback import format_exc
from typing import Any

import pluggy
from pydantic import BaseModel

from tamp_core import builtin, hookspecs
from tamp_core.errors import ComponentError
from tamp_core.roles import ROLES, Component, role_of

PROVIDERS: dict[tuple[str, str], tuple[str, str]] = {
    ("task_planner", "smt"): ("tamp-planner-smt", "plugins/planners/smt"),
    ("grounder", "sampling"): ("tamp-grounder-sampling", "plugins/grounders/sampling"),
    ("grounder", "aabb-mip"): ("tamp-grounder-opt", "plugins/grounders/optimization"),
    ("grounder", "circle-miqcp"): ("tamp-grounder-opt", "plugins/grounders/optimization"),
    ("motion", "planar"): ("tamp-sim-planar", "plugins/sims/planar"),
    ("motion", "sapien-ompl"): ("tamp-sim-sapien", "plugins/sims/sapien"),
}
"""Which distribution provides each shipped plugin component: the owner of its bare name, and
the install command when it is missing."""

CORE = "tamp-core"
"""The distribution of the components built into tamp-core; it owns their names too."""

NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
"""What a component name may be: no spaces, and no ``:``, which qualifies a name."""


@dataclass(frozen=True)
class Entry:
    """A registered component: its role and name, its class, and where it comes from."""

    role: str
    name: str
    cls: type[Any]
    """The component's class, checked when it was registered (:func:`component_problem`): a
    subclass of its role with a ``name`` (and, for the roles that take options, ``Options``)."""
    distribution: str
    version: str
    entry_point: str = ""

    @property
    def label(self) -> str:
        """How messages name the component: ``grounder 'grid' (tamp-grid-grounder)``."""
        return f"{role_label(self.role)} {self.name!r} ({self.distribution})"

    @property
    def qualified(self) -> str:
        """The name that always means this component: ``distribution:name``."""
        return f"{self.distribution}:{self.name}"


@dataclass(frozen=True)
class BrokenPlugin:
    """A plugin, or one component of it, that could not be registered, and why."""

    entry_point: str
    distribution: str
    error: str
    traceback: str | None = None
    """The formatted traceback when loading raised (``tamp plugins --traceback``)."""


@dataclass(frozen=True)
class Clash:
    """Components of one role and name from several distributions."""

    role: str
    name: str
    entries: tuple[Entry, ...]
    holder: Entry | None
    """The one the bare name means (the shipped one), or None: the name is ambiguous."""

    def __str__(self) -> str:
        what = f"{role_label(self.role)} {self.name!r}"
        if self.holder is None:
            names = " or ".join(repr(e.qualified) for e in self.entries)
            dists = " and ".join(e.distribution for e in self.entries)
            return f"{what} is provided by {dists}: a pipeline must name one, {names}"
        others = [e for e in self.entries if e is not self.holder]
        return (
            f"{what} of {', '.join(e.distribution for e in others)} clashes with the shipped one "
            f"of {self.holder.distribution}, which the name means; name the other "
            + " or ".join(repr(e.qualified) for e in others)
        )


@dataclass(frozen=True)
class Plugin:
    """A loaded plugin: its entry point, distribution and the plugin API it declares."""

    entry_point: str
    distribution: str
    version: str
    api: str | None
    """Its ``TAMP_PLUGIN_API``, or None when it declares none."""


class ComponentRejected(TypeError):
    """A class a plugin returned that cannot be registered; the message says why."""


def role_label(role: str) -> str:
    """A role as prose: ``task planner``, ``motion backend``, ``feedback policy``."""
    return {"motion": "motion backend", "feedback": "feedback policy"}.get(
        role, role.replace("_", " ")
    )


def normalize(distribution: str) -> str:
    """A distribution name compared as pip does (PEP 503): ``Tamp_Grid`` is ``tamp-grid``."""
    return re.sub(r"[-_.]+", "-", distribution).lower()


def component_problem(cls: object) -> str | None:
    """Why ``cls`` cannot be registered as a component, or None if it can."""
    if not inspect.isclass(cls):
        return f"{cls!r} is not a class"
    qual = f"{cls.__module__}.{cls.__qualname__}"
    try:
        role = role_of(cls)
    except TypeError:
        bases = ", ".join(f"{b.__module__}.{b.__name__}" for b in ROLES.values())
        return f"{qual} subclasses none of the roles ({bases})"
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(getattr(cls, "__abstractmethods__", ())))
        return f"{qual} is abstract: it does not implement {missing}"
    name = getattr(cls, "name", None)
    if not isinstance(name, str):
        return f"{qual} has no name: set the class attribute name = '...' ({role_label(role)})"
    if not NAME.match(name):
        return f"{qual}.name {name!r} is not a component name (letters, digits, '.', '_', '-')"
    if issubclass(cls, Component):
        options = getattr(cls, "Options", None)
        if not (inspect.isclass(options) and issubclass(options, BaseModel)):
            return f"{qual}.Options is {options!r}, not a pydantic model"
    return None


def api_problem(declared: object) -> str | None:
    """Why a plugin declaring ``TAMP_PLUGIN_API = declared`` cannot load, or None if it can.

    A plugin written for ``MAJOR.MINOR`` works with a tamp-core of the same major version and
    at least that minor version (see docs/plugins.md, "Stability").
    """
    ours = hookspecs.PLUGIN_API_VERSION
    match = re.fullmatch(r"(\d+)\.(\d+)", declared) if isinstance(declared, str) else None
    if match is None:
        return f"TAMP_PLUGIN_API = {declared!r} is not a version 'MAJOR.MINOR' (this tamp-core: {ours!r})"
    major, minor = map(int, match.groups())
    our_major, our_minor = map(int, ours.split("."))
    if major != our_major or minor > our_minor:
        return (
            f"written for plugin API {declared}, but this tamp-core provides {ours}: install a "
            f"tamp-core that provides {major}.{minor} or later {major}.x, or a version of the "
            f"plugin written for {our_major}.x"
        )
    return None


class Registry:
    """Components by role and name, as the installed plugins registered them.

    A registry from :func:`load_registry` loads its entry points lazily: asking for a shipped
    name (:data:`PROVIDERS`, or one of tamp-core's own) imports only the distribution that owns
    it, since no other distribution can change what that name means; asking for anything else,
    or reading :attr:`entries`, :attr:`components`, :attr:`broken`, :attr:`plugins`,
    :attr:`clashes` or :meth:`names`, loads every entry point first. So a solve with the planar
    backend never imports the SAPIEN plugin, and what a reader sees is the same whatever was
    asked before: the lists are kept in the fixed load order (by distribution, then entry
    point), not in the order entry points happened to load.
    """

    def __init__(self) -> None:
        self._entries: dict[tuple[str, str], Entry] = {}
        self._components: list[Entry] = []
        self._broken: list[BrokenPlugin] = []
        self._plugins: list[Plugin] = []
        self.skipped: list[tuple[str, str]] = []
        """Entry points (name, distribution) the controls below left out."""
        self.controls = ""
        """The control that skipped them: ``TAMP_PLUGINS=smt,planar`` or
        ``TAMP_DISABLE_PLUGIN_AUTOLOAD=1``; empty when none is set."""
        self._pending: list[tuple[int, EntryPoint]] = []
        """Entry points found but not loaded yet, with their rank in the load order."""
        self._rank: dict[str, int] = {}
        """Each loaded entry point's rank (by ``distribution:entry_point``); tamp-core's own
        and components added by hand come first, in the order they were added."""
        self._manager: pluggy.PluginManager | None = None

    def __getstate__(self) -> dict[str, object]:
        """Picklable, as a registry of classes is (a Ray task may carry one): pluggy's manager
        holds the plugin modules, and a new one is made for what is still to load."""
        return {**self.__dict__, "_manager": None}

    @property
    def entries(self) -> dict[tuple[str, str], Entry]:
        """What each bare ``(role, name)`` means (absent when ambiguous)."""
        self.load_all()
        return self._entries

    @property
    def components(self) -> list[Entry]:
        """Every registered component, in load order, including those only reachable
        qualified."""
        self.load_all()
        return self._components

    @property
    def broken(self) -> list[BrokenPlugin]:
        self.load_all()
        return self._broken

    @property
    def plugins(self) -> list[Plugin]:
        self.load_all()
        return self._plugins

    def load_all(self) -> None:
        """Load every entry point not loaded yet."""
        self._load(lambda _dist: True)

    def _load(self, wanted: Callable[[str], bool]) -> None:
        """Load the pending entry points whose (normalized) distribution is ``wanted``."""
        if not self._pending:
            return
        now = [(r, ep) for r, ep in self._pending if wanted(normalize(_dist_name(ep)))]
        if not now:
            return
        self._pending = [(r, ep) for r, ep in self._pending if (r, ep) not in now]
        manager = self._manager or _manager()
        self._manager = manager
        for rank, ep in now:
            _load_entry_point(self, manager, ep, rank)
        order = self._order
        self._components.sort(key=lambda e: order(e.distribution, e.entry_point))
        self._broken.sort(key=lambda b: order(b.distribution, b.entry_point))
        self._plugins.sort(key=lambda p: order(p.distribution, p.entry_point))

    def _order(self, dist: str, entry_point: str) -> int:
        return self._rank.get(f"{normalize(dist)}:{entry_point}", -1)

    def add(self, cls: type[Any], distribution: str, version: str, entry_point: str = "") -> Entry:
        """Register ``cls``; :class:`ComponentRejected` says why it cannot be."""
        problem = component_problem(cls)
        if problem is not None:
            raise ComponentRejected(problem)
        entry = Entry(role_of(cls), cls.name, cls, distribution, version, entry_point)
        key = (entry.role, entry.name)
        for other in self._all(key):
            if normalize(other.distribution) == normalize(distribution):
                raise ComponentRejected(
                    f"{cls.__module__}.{cls.__qualname__}: {distribution} already provides a "
                    f"{role_label(entry.role)} named {entry.name!r} "
                    f"({other.cls.__module__}.{other.cls.__qualname__})"
                )
        self._components.append(entry)
        holder = self._holder(key)
        if holder is None:
            self._entries.pop(key, None)
        else:
            self._entries[key] = holder
        return entry

    def _all(self, key: tuple[str, str]) -> list[Entry]:
        """The components of ``key`` loaded so far."""
        return [e for e in self._components if (e.role, e.name) == key]

    def _holder(self, key: tuple[str, str]) -> Entry | None:
        """The component a bare name means: the shipped one, else the only one."""
        candidates = self._all(key)
        owner = shipped_by(key, candidates)
        if owner is not None:
            return next((e for e in candidates if normalize(e.distribution) == owner), None)
        return candidates[0] if len(candidates) == 1 else None

    @property
    def clashes(self) -> list[Clash]:
        """Every role and name that more than one distribution provides."""
        self.load_all()
        keys = sorted({(e.role, e.name) for e in self._components})
        out = []
        for key in keys:
            same = tuple(self._all(key))
            if len(same) > 1:
                out.append(Clash(key[0], key[1], same, self.entries.get(key)))
        return out

    def names(self, role: str) -> list[str]:
        return sorted(name for r, name in self.entries if r == role)

    def get(self, role: str, name: str, source: str = "pipeline", field: str = "") -> type[Any]:
        """The class of a component, or an error that says how to get it."""
        return self.entry(role, name, source, field).cls

    def entry(self, role: str, name: str, source: str = "pipeline", field: str = "") -> Entry:
        """The component ``name`` (bare, or ``distribution:name``) of ``role``, or a
        :class:`ComponentError` that says how to get it."""
        if role not in ROLES:
            raise ValueError(f"unknown role {role!r}")
        field = field or f"{role}.name"
        if ":" in name:
            return self._qualified(role, name, source, field)
        owner = shipped_by((role, name), self._all((role, name)))
        if owner is not None:  # only its owner can provide what the name means
            self._load(lambda dist: dist == owner)
            entry = self._entries.get((role, name))
            if entry is not None and normalize(entry.distribution) == owner:
                return entry
        entry = self.entries.get((role, name))
        if entry is not None:
            return entry
        raise ComponentError(source, field, self._missing(role, name))

    def _qualified(self, role: str, name: str, source: str, field: str) -> Entry:
        dist, _, bare = name.rpartition(":")
        self._load(lambda d: d == normalize(dist))
        for e in self._all((role, bare)):
            if normalize(e.distribution) == normalize(dist):
                return e
        ours = [e for e in self.components if normalize(e.distribution) == normalize(dist)]
        for e in ours:
            if (e.role, e.name) == (role, bare):
                return e
        what = f"{role_label(role)} {name!r}"
        if ours:
            same_role = sorted(e.name for e in ours if e.role == role)
            has = f"its {role_label(role)}s: {', '.join(same_role)}" if same_role else "none"
            message = f"{what}: {dist} provides no {role_label(role)} {bare!r} ({has})"
        elif broken := self._broken_of(dist):
            message = f"{what}: {dist} failed to load: {broken.error}"
        elif skipped := [ep for ep, d in self.skipped if normalize(d) == normalize(dist)]:
            message = f"{what}: {self._left_out(dist, skipped[0])}"
        else:
            message = f"{what}: no distribution {dist!r} with components is installed"
        raise ComponentError(source, field, message)

    def _missing(self, role: str, name: str) -> str:
        """Why a bare name resolves to nothing, and what to do about it."""
        what = f"{role_label(role)} {name!r}"
        same = self._all((role, name))
        elsewhere = ", ".join(repr(e.qualified) for e in same)
        provider = PROVIDERS.get((role, name))
        if provider is None and len(same) > 1:
            return str(Clash(role, name, tuple(same), None))
        if provider is not None:
            dist, folder = provider
            also = f"; installed under that name: {elsewhere}" if same else ""
            if broken := self._broken_of(dist):
                return f"{what} comes from {dist}, which failed to load: {broken.error}{also}"
            if skipped := [ep for ep, d in self.skipped if normalize(d) == normalize(dist)]:
                return f"{what} comes from {dist}: {self._left_out(dist, skipped[0])}{also}"
            return (
                f"{what} is not installed: it is provided by {dist} (pip install -e {folder}){also}"
            )
        loaded = ", ".join(self.names(role)) or "none"
        message = f"unknown {what}{self._did_you_mean(role, name)}"
        message += f"; {'loaded' if self.controls else 'installed'}: {loaded}"
        if ambiguous := self._ambiguous(role):
            message += "; named with their distribution only, as more than one provides them: "
            message += ", ".join(repr(e.qualified) for e in ambiguous)
        if self.skipped:
            left_out = ", ".join(f"{ep} ({d})" for ep, d in self.skipped)
            message += (
                f"; {self.controls} leaves out the entry points {left_out}: " + self._how_to_load()
            )
        third_party = [b for b in self.broken if normalize(b.distribution) != normalize(CORE)]
        if third_party:
            failed = "; ".join(
                f"{b.entry_point!r} of {b.distribution}: {b.error}" for b in third_party
            )
            message += f"; plugins that failed to load, which may provide it: {failed}"
        return message

    def _ambiguous(self, role: str) -> list[Entry]:
        """The components of ``role`` whose bare name means none of them (a clash)."""
        return [e for e in self.components if e.role == role and (role, e.name) not in self.entries]

    def _did_you_mean(self, role: str, name: str) -> str:
        """`` (did you mean 'x'?)`` for the names of ``role`` close to ``name`` (a typo), each
        as a pipeline must write it: a clashing one once per distribution, qualified."""
        names = sorted({e.name for e in self.components if e.role == role})
        close = difflib.get_close_matches(name, names, n=3, cutoff=0.6)
        spelled = [repr(match) for match in close if (role, match) in self.entries]
        spelled += [repr(e.qualified) for e in self._ambiguous(role) if e.name in close]
        return f" (did you mean {' or '.join(spelled)}?)" if spelled else ""

    def _broken_of(self, dist: str) -> BrokenPlugin | None:
        return next((b for b in self.broken if normalize(b.distribution) == normalize(dist)), None)

    def _left_out(self, dist: str, entry_point: str) -> str:
        return f"{self.controls} leaves out its entry point {entry_point!r}: " + self._how_to_load(
            entry_point
        )

    def _how_to_load(self, entry_point: str | None = None) -> str:
        if self.controls.startswith("TAMP_DISABLE_PLUGIN_AUTOLOAD"):
            return "unset TAMP_DISABLE_PLUGIN_AUTOLOAD to load plugins"
        if entry_point is None:
            return "add the one that provides it to TAMP_PLUGINS, or unset TAMP_PLUGINS"
        allowed = self.controls.partition("=")[2]
        return f"use TAMP_PLUGINS={allowed},{entry_point}, or unset TAMP_PLUGINS"


def shipped_by(key: tuple[str, str], candidates: list[Entry]) -> str | None:
    """The (normalized) distribution that owns a bare name, if the name is a shipped one."""
    provider = PROVIDERS.get(key)
    if provider is not None:
        return normalize(provider[0])
    if any(normalize(e.distribution) == CORE for e in candidates):
        return CORE
    return None


def _controls() -> tuple[str, set[str] | None]:
    """The control in force and the entry points it allows (None: all)."""
    if os.environ.get("TAMP_DISABLE_PLUGIN_AUTOLOAD", "").strip() not in ("", "0"):
        return "TAMP_DISABLE_PLUGIN_AUTOLOAD=1", set()
    allow = os.environ.get("TAMP_PLUGINS", "").strip()
    if not allow:
        return "", None
    names = [n.strip() for n in allow.split(",") if n.strip()]
    return f"TAMP_PLUGINS={','.join(names)}", set(names)


def load_registry() -> Registry:
    """Discover plugins through the ``tamp_core`` entry points and collect their components.

    Discovery reads the installed distributions' metadata only; each entry point is imported
    when the registry first needs it (see :class:`Registry`). Never raises for a plugin's
    fault: see :attr:`Registry.broken`.
    """
    registry = Registry()
    registry.controls, allowed = _controls()
    _register(registry, builtin, "core", CORE, _version(CORE))
    found = sorted(
        entry_points(group=hookspecs.PROJECT),
        key=lambda ep: (normalize(_dist_name(ep)), ep.name),
    )
    for rank, ep in enumerate(found):
        dist = _dist_name(ep)
        if ep.name == "core" and normalize(dist) == CORE:
            continue
        if allowed is not None and ep.name not in allowed:
            registry.skipped.append((ep.name, dist))
            continue
        registry._pending.append((rank, ep))
    return registry


def _dist_name(ep: EntryPoint) -> str:
    return ep.dist.name if ep.dist else "?"


def _manager() -> pluggy.PluginManager:
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    return manager


def _load_entry_point(
    registry: Registry, manager: pluggy.PluginManager, ep: EntryPoint, rank: int
) -> None:
    """Import one plugin and add its components, recording whatever is wrong with it."""
    dist = _dist_name(ep)
    registry._rank[f"{normalize(dist)}:{ep.name}"] = rank
    version = ep.dist.version if ep.dist else "?"
    try:
        module = ep.load()
        manager.register(module, name=f"{dist}:{ep.name}")
    except Exception as err:  # noqa: BLE001 - any import error is reported, not raised
        registry._broken.append(BrokenPlugin(ep.name, dist, _error(err), format_exc()))
        return
    _register(registry, module, ep.name, dist, version)


def _register(
    registry: Registry, module: object, entry_point: str, dist: str, version: str
) -> None:
    """Add the components of one plugin module, recording whatever is wrong with it."""

    def broken(message: str, traceback: str | None = None) -> None:
        registry._broken.append(BrokenPlugin(entry_point, dist, message, traceback))

    declared = getattr(module, "TAMP_PLUGIN_API", None)
    if declared is not None and (problem := api_problem(declared)) is not None:
        return broken(problem)
    impl = getattr(module, "tamp_components", None)
    if not callable(impl):
        return broken("provides no tamp_components() hook")
    try:
        components = impl()
    except Exception as err:  # noqa: BLE001 - a plugin importing lazily fails here
        return broken(_error(err), format_exc())
    if not isinstance(components, list | tuple):
        kind = type(components).__name__
        return broken(f"tamp_components() returned a {kind}, expected a list of component classes")
    registry._plugins.append(Plugin(entry_point, dist, version, declared))
    for cls in components:
        try:
            registry.add(cls, dist, version, entry_point)
        except ComponentRejected as err:
            broken(f"component {err}")


def _error(err: BaseException) -> str:
    return " ".join(f"{type(err).__name__}: {err}".split())


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "?"
