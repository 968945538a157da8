"""Pipelines the optimization grounder's tests solve with."""

from __future__ import annotations

from tamp_core.pipeline import PipelineSpec


def opt_iis_with(**options) -> PipelineSpec:
    """OPT-IIS (the SMT planner, the planar backend) with these options of its grounder."""
    return PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt", "options": {"max_horizon": 40}},
            "grounder": {"name": "opt", "options": options},
            "feedback": "iis",
            "motion": {"name": "planar"},
        }
    )
