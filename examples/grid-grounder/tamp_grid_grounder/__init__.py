"""tamp-grid-grounder: the ``grid`` grounder, an example of a tamp-core plugin."""

from tamp_core import hookimpl

TAMP_PLUGIN_API = "1.2"
"""The tamp-core plugin API this plugin is written against (1.1: roles generic in their
options, ``Grounder[GridOptions]``); checked when it loads."""


@hookimpl
def tamp_components() -> list[type]:
    """The components this plugin adds (imported here, so a broken import names the plugin)."""
    from tamp_grid_grounder.grounder import GridGrounder

    return [GridGrounder]
