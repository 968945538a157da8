"""Region goals and fixed obstacles in the optimization grounders: a region goal's pose is a
buffer's variables confined to the rectangle, a fixed obstacle a constant in every group.

The scene (``tests/regions.py``): the region's free part nearest the target's start is the
strip left of the obstacle, and its nearest corner is the optimum.
"""

from __future__ import annotations

import pytest
from tamp_grounder_opt.formulation.freespace import free_space
from tamp_grounder_opt.formulation.model import MARGIN_M, ModelBuilder

from tamp_core.domains import ground
from tamp_core.pipeline import PipelineSpec
from tamp_core.skeleton import Skeleton
from tamp_core.testing import solve_and_validate
from tests.regions import OPTIMUM, region_problem

PICK_PLACE = ["pick(target)", "place(target)"]


def _final(plan) -> tuple[float, float, float]:
    return plan.actions[-1].object_pose


@pytest.mark.parametrize("pipeline", ["opt", "opt-iis"])
def test_aabb_mip_picks_the_nearest_corner_of_the_free_part(registry, pipeline):
    plan = solve_and_validate(region_problem(), pipeline, registry)
    assert plan.stats.makespan == 2 and plan.stats.objective_optimal
    x, y, theta = _final(plan)
    assert (x, y) == pytest.approx(OPTIMUM, abs=2 * MARGIN_M)


def test_aabb_mip_with_scip_and_the_squared_objective_agrees(registry):
    """opt and opt-iis ground boxes with HiGHS and L1; the paper's objective has the same
    optimum here (the nearest corner is nearest in both norms)."""
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt"},
            "grounder": {"name": "aabb-mip", "options": {"solver": "scip", "objective": "squared"}},
            "feedback": "iis",
            "motion": {"name": "planar"},
        }
    )
    plan = solve_and_validate(region_problem(), spec, registry)
    assert _final(plan)[:2] == pytest.approx(OPTIMUM, abs=2 * MARGIN_M)


def test_circle_miqcp_places_the_cylinder_left_of_the_wall(registry):
    """The disc of radius 20 mm left of the wall (radius 30 mm at x 0.46), as low as the
    region lets it be (y 0.09): the nearest free point to the start is at x 0.46 - 0.04."""
    problem = region_problem("cylinder")
    assert not problem.by_name["target"].is_box_model  # so opt-iis grounds with circle-miqcp
    plan = solve_and_validate(problem, "opt-iis", registry)
    x, y, _ = _final(plan)
    assert y == pytest.approx(0.09, abs=1e-4) and x == pytest.approx(0.42, abs=1e-4)


def test_the_region_bounds_the_variables_and_the_wall_is_a_constant_in_the_groups():
    problem = region_problem()
    skeleton = Skeleton.from_actions(ground(problem), PICK_PLACE)
    gm = ModelBuilder(problem, "aabb", "l1").build(skeleton)
    m = gm.model
    assert (m.x_1.lb, m.x_1.ub, m.y_1.lb, m.y_1.ub) == pytest.approx((0.35, 0.55, 0.07, 0.17))
    at = {(g.step, g.rule, g.other) for g in gm.groups}
    assert {(1, "goal", None), (1, "object-overlap", "wall"), (1, "hand-clearance", "wall")} <= at
    assert gm.hand_at == {0: None, 1: 1}  # the release's position is a variable


def test_free_space_confines_a_region_goal_to_its_region():
    problem = region_problem()
    skeleton = Skeleton.from_actions(ground(problem), PICK_PLACE)
    regions = free_space(problem, skeleton)[1]
    for r in regions:  # the target's centre stays 20 mm inside the region
        assert r.box.x == pytest.approx((0.37, 0.53)) and r.box.y == pytest.approx((0.09, 0.15))
        assert len(r.blocked)  # the wall


def test_bounds_far_from_the_region_make_the_program_empty_not_invalid():
    """A guessed cost whose bounds miss the region: no grounding within them (gm.empty)."""
    from tamp_grounder_opt.formulation.bounds import Box

    problem = region_problem()
    skeleton = Skeleton.from_actions(ground(problem), PICK_PLACE)
    gm = ModelBuilder(problem, "aabb", "l1").build(skeleton, {1: Box((0.2, 0.3), (-0.2, -0.1))})
    assert "goal" in [g.rule for g in gm.empty]  # (the point left is in the wall, too)
    assert gm.model.x_1.lb == gm.model.x_1.ub == pytest.approx(0.45)
