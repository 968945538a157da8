"""The pluggy hook a plugin implements to contribute components."""

from __future__ import annotations

import pluggy

PROJECT = "tamp_core"
"""The pluggy project name and the entry-point group plugins are found in."""

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def tamp_components() -> list[type]:
    """Return the component classes this plugin provides.

    Each class subclasses one role of :mod:`tamp_core.roles` and sets ``name``; the registry
    files it under that role and name.
    """
