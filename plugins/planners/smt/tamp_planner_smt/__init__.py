"""tamp-planner-smt: the ``smt`` task planner (PySMT on Z3)."""

from tamp_core.hookspecs import hookimpl

TAMP_PLUGIN_API = "1.0"
"""The tamp-core plugin API this plugin is written against (checked when it loads)."""


@hookimpl
def tamp_components() -> list[type]:
    from tamp_planner_smt.planner import SmtPlanner

    return [SmtPlanner]
