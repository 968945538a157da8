"""Plugin discovery and the component registry.

Plugins are distributions with entry points in the group ``tamp_core``; each entry point is a
module implementing :func:`tamp_core.hookspecs.tamp_components`. ``TAMP_PLUGINS=a,b`` loads only
the entry points named there; ``TAMP_DISABLE_PLUGIN_AUTOLOAD=1`` loads none but the built-ins.
Entry points are loaded one at a time so a broken plugin is reported by name, with its
distribution, and never takes the others down or turns into a silent fallback.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib.metadata import entry_points

import pluggy

from tamp_core import builtin, hookspecs
from tamp_core.errors import ComponentError
from tamp_core.roles import ROLES, role_of

PROVIDERS: dict[tuple[str, str], tuple[str, str]] = {
    ("task_planner", "smt"): ("tamp-planner-smt", "plugins/planners/smt"),
    ("grounder", "sampling"): ("tamp-grounder-sampling", "plugins/grounders/sampling"),
    ("grounder", "aabb-mip"): ("tamp-grounder-opt", "plugins/grounders/optimization"),
    ("grounder", "circle-miqcp"): ("tamp-grounder-opt", "plugins/grounders/optimization"),
    ("motion", "planar"): ("tamp-sim-planar", "plugins/sims/planar"),
    ("motion", "sapien-ompl"): ("tamp-sim-sapien", "plugins/sims/sapien"),
}
"""Which distribution provides each known component, for the message when one is missing."""


@dataclass(frozen=True)
class Entry:
    role: str
    name: str
    cls: type
    distribution: str
    version: str

    @property
    def label(self) -> str:
        """How messages name the component: ``grounder 'grid' (tamp-grid-grounder)``."""
        return f"{role_label(self.role)} {self.name!r} ({self.distribution})"


def role_label(role: str) -> str:
    """A role as prose: ``task planner``, ``motion backend``, ``feedback policy``."""
    return {"motion": "motion backend", "feedback": "feedback policy"}.get(
        role, role.replace("_", " ")
    )


@dataclass(frozen=True)
class BrokenPlugin:
    entry_point: str
    distribution: str
    error: str


class Registry:
    """Components by role and name, as the installed plugins registered them."""

    def __init__(self) -> None:
        self.entries: dict[tuple[str, str], Entry] = {}
        self.broken: list[BrokenPlugin] = []

    def add(self, cls: type, distribution: str, version: str) -> None:
        role = role_of(cls)
        self.entries[(role, cls.name)] = Entry(role, cls.name, cls, distribution, version)

    def names(self, role: str) -> list[str]:
        return sorted(name for r, name in self.entries if r == role)

    def get(self, role: str, name: str, source: str = "pipeline", field: str = "") -> type:
        """The class of a component, or an error that says how to get it."""
        return self.entry(role, name, source, field).cls

    def entry(self, role: str, name: str, source: str = "pipeline", field: str = "") -> Entry:
        """The registered component, or an error that says how to get it."""
        if role not in ROLES:
            raise ValueError(f"unknown role {role!r}")
        entry = self.entries.get((role, name))
        if entry is not None:
            return entry
        field = field or f"{role}.name"
        provider = PROVIDERS.get((role, name))
        if provider is not None:
            dist, folder = provider
            for broken in self.broken:
                if broken.distribution == dist:
                    raise ComponentError(
                        source,
                        field,
                        f"{role.replace('_', ' ')} {name!r} comes from {dist}, which failed to "
                        f"load: {broken.error}",
                    )
            raise ComponentError(
                source,
                field,
                f"{role.replace('_', ' ')} {name!r} is not installed: it is provided by {dist} "
                f"(pip install -e {folder})",
            )
        known = ", ".join(self.names(role)) or "none installed"
        raise ComponentError(
            source, field, f"unknown {role.replace('_', ' ')} {name!r}; installed: {known}"
        )


def _allowed(name: str) -> bool:
    if os.environ.get("TAMP_DISABLE_PLUGIN_AUTOLOAD", "").strip() not in ("", "0"):
        return False
    allow = os.environ.get("TAMP_PLUGINS", "").strip()
    return not allow or name in {n.strip() for n in allow.split(",")}


def load_registry() -> Registry:
    """Discover plugins through the ``tamp_core`` entry points and collect their components."""
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    manager.register(builtin, name="core")
    origin = {"core": ("tamp-core", _version("tamp-core"))}
    registry = Registry()
    for ep in entry_points(group=hookspecs.PROJECT):
        if ep.name == "core" or not _allowed(ep.name) or manager.get_plugin(ep.name):
            continue
        dist = ep.dist.name if ep.dist else "?"
        try:
            manager.register(ep.load(), name=ep.name)
        except Exception as err:  # noqa: BLE001 - any import error is reported, not raised
            registry.broken.append(BrokenPlugin(ep.name, dist, f"{type(err).__name__}: {err}"))
            continue
        origin[ep.name] = (dist, ep.dist.version if ep.dist else "?")
    for plugin in manager.get_plugins():
        name = manager.get_name(plugin)
        impl = getattr(plugin, "tamp_components", None)
        if impl is None:
            continue
        dist, version = origin.get(name, ("?", "?"))
        try:
            components = impl()
        except Exception as err:  # noqa: BLE001 - a plugin importing lazily fails here
            registry.broken.append(BrokenPlugin(name, dist, f"{type(err).__name__}: {err}"))
            continue
        for cls in components:
            registry.add(cls, dist, version)
    return registry


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "?"
