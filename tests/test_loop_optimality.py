"""``stats.makespan_optimal``: true exactly when every skeleton the planner left behind was
proven ungroundable and the planner is complete (shortest skeletons first)."""

from __future__ import annotations

from tamp_core.families.op import OpFamily
from tamp_core.families.rearrange import RearrangeFamily
from tamp_core.loop import solve


def _all_proofs(plan) -> bool:
    return all(entry.proofs == entry.constraints for entry in plan.learnt)


def test_a_plan_found_after_proofs_only_has_an_optimal_makespan(registry):
    """Six discs at density 0.5: every constraint the IIS teaches on the way is a proof (a
    conflict among fixed places, or a stay), so the plan's length is the shortest."""
    plan = solve(RearrangeFamily().generate(6, 1, "circle", density=0.5), "opt-iis", registry)
    assert plan.status == "solved"
    assert plan.learnt and _all_proofs(plan)
    assert plan.stats.makespan_optimal is True


def test_a_sampling_failure_leaves_the_makespan_unproven(registry):
    """smp2 blocks a state-action pair after a sampling failure, which proves nothing."""
    plan = solve(OpFamily().generate(6, 0, "box"), "smp2", registry, timeout_s=120)
    assert plan.status == "solved"
    assert plan.stats.skeletons > 1 and not _all_proofs(plan)
    assert plan.stats.makespan_optimal is False


def test_one_constraint_that_proves_nothing_leaves_the_makespan_unproven(registry):
    """Four discs at density 0.5, seed 0: one of the 61 constraints learnt is no proof (the
    paper's heuristic over a buffer), so a shorter plan is not ruled out."""
    plan = solve(RearrangeFamily().generate(4, 0, "circle", density=0.5), "opt-iis", registry)
    assert plan.status == "solved"
    assert not _all_proofs(plan)
    assert plan.stats.makespan_optimal is False


def test_an_unsolved_plan_has_no_makespan_claim(registry):
    plan = solve(RearrangeFamily().generate(3, 4, "circle", density=0.6), "opt-iis", registry)
    assert plan.status == "infeasible"
    assert plan.stats.makespan is None and plan.stats.makespan_optimal is None
