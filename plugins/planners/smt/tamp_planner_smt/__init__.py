"""tamp-planner-smt: the ``smt`` task planner (PySMT on Z3)."""

from tamp_core.hookspecs import hookimpl


@hookimpl
def tamp_components() -> list[type]:
    from tamp_planner_smt.planner import SmtPlanner

    return [SmtPlanner]
