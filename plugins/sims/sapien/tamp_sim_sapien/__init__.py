"""tamp-sim-sapien: the ``sapien-ompl`` motion backend (a UR5 in SAPIEN, OMPL in joint space)."""

from tamp_core.hookspecs import hookimpl


@hookimpl
def tamp_components() -> list[type]:
    from tamp_sim_sapien.backend import SapienOmplBackend

    return [SapienOmplBackend]
