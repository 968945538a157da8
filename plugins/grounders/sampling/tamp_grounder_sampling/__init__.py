"""tamp-grounder-sampling: the ``sampling`` grounder (SMP1, SMP2)."""

from tamp_core.hookspecs import hookimpl

TAMP_PLUGIN_API = "1.2"
"""The tamp-core plugin API this plugin is written against (checked when it loads); 1.1 for
the roles generic in their options model."""


@hookimpl
def tamp_components() -> list[type]:
    from tamp_grounder_sampling.sampler import SamplingGrounder

    return [SamplingGrounder]
