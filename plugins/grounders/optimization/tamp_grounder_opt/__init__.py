"""tamp-grounder-opt: the ``aabb-mip`` and ``circle-miqcp`` grounders and IIS feedback."""

from tamp_core.hookspecs import hookimpl


@hookimpl
def tamp_components() -> list[type]:
    from tamp_grounder_opt.grounder import AabbMipGrounder, CircleMiqcpGrounder

    return [AabbMipGrounder, CircleMiqcpGrounder]
