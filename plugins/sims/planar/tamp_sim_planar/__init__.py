"""tamp-sim-planar: the ``planar`` motion backend."""

from tamp_core.hookspecs import hookimpl

TAMP_PLUGIN_API = "1.0"
"""The tamp-core plugin API this plugin is written against (checked when it loads)."""


@hookimpl
def tamp_components() -> list[type]:
    from tamp_sim_planar.backend import PlanarBackend

    return [PlanarBackend]
