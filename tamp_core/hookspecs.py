"""The pluggy hook a plugin implements to contribute components, and the plugin API's version.

A plugin's entry-point module implements :func:`tamp_components` and may declare the plugin API
it was written against as a module attribute, ``TAMP_PLUGIN_API = "1.0"``. The registry loads
it only if this tamp-core provides that major version at that minor version or later, and
reports it broken, with the reason, otherwise (docs/plugins.md, "Stability").
"""

from __future__ import annotations

import pluggy

PROJECT = "tamp_core"
"""The pluggy project name and the entry-point group plugins are found in."""

PLUGIN_API_VERSION = "1.2"
"""The plugin API this tamp-core provides, ``MAJOR.MINOR``: the role interfaces, the result
types, this hook and the testing kit. A minor version only adds; a major version may change.

- 1.0: the roles, result types, hook and testing kit.
- 1.1: the roles are generic in their options model (``class G(Grounder[GOptions])`` sets
  ``Options`` and types ``self.options``); a plugin that subclasses them so declares "1.1".
- 1.2: ``Grounder.ground_from(skeleton, start, check, deadline)``, with a default (``ground``):
  the loop's incumbent is grounded from a start the core found."""

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)
"""The decorator of a plugin's hook: ``@hookimpl`` over its ``tamp_components()``."""


@hookspec
def tamp_components() -> list[type]:
    """Return the component classes this plugin provides.

    Each class subclasses one role of :mod:`tamp_core.roles` and sets ``name``; the registry
    files it under that role and name.
    """
    raise NotImplementedError  # a specification: pluggy calls the plugins' implementations
