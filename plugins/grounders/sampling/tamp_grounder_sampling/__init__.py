"""tamp-grounder-sampling: the ``sampling`` grounder (SMP1, SMP2)."""

from tamp_core.hookspecs import hookimpl


@hookimpl
def tamp_components() -> list[type]:
    from tamp_grounder_sampling.sampler import SamplingGrounder

    return [SamplingGrounder]
