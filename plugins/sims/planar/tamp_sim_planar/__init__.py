"""tamp-sim-planar: the ``planar`` motion backend."""

from tamp_core.hookspecs import hookimpl


@hookimpl
def tamp_components() -> list[type]:
    from tamp_sim_planar.backend import PlanarBackend

    return [PlanarBackend]
