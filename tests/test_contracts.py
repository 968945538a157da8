"""Contract checks in the loop: every way a third-party component can break its contract ends
in status ``error`` with one line naming the component and its distribution, never ``solved``.

The broken components are real classes in a real distribution (entry points on ``sys.path``),
found by the real registry and run through the real loop with the real planner and backend.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from tamp_core.contracts import ContractError, check_grounding
from tamp_core.grounding import Grounding
from tamp_core.loop import solve
from tamp_core.pipeline import PipelineSpec
from tamp_core.plugins import load_registry
from tamp_core.skeleton import Skeleton
from tests.conftest import fake_distribution, op_problem

DIST = "tamp-bad-components"

SOURCE = """
from dataclasses import replace

from tamp_core.grounding import Grounding, GroundingResult, GroundingStatus
from tamp_core.hookspecs import hookimpl
from tamp_core.roles import Family, MotionBackend, MotionResult
from tamp_grounder_sampling.sampler import SamplingGrounder
from tamp_planner_smt.planner import SmtPlanner


class Honest(SamplingGrounder):
    name = "honest"


class _Corrupting(SamplingGrounder):
    '''Grounds with the real sampler, then breaks the result in one way.'''

    def ground(self, skeleton, check, deadline):
        result = super().ground(skeleton, check, deadline)
        if result.status != GroundingStatus.GROUNDED:
            return result
        return self.corrupt(result, list(result.grounding.steps))


class Empty(_Corrupting):
    name = "empty"

    def corrupt(self, result, steps):
        return replace(result, grounding=Grounding(()))


class Short(_Corrupting):
    name = "short"

    def corrupt(self, result, steps):
        return replace(result, grounding=Grounding(tuple(steps[:-1])))


class WrongAction(_Corrupting):
    name = "wrong-action"

    def corrupt(self, result, steps):
        steps[0] = replace(steps[0], action="pick(zz)")
        return replace(result, grounding=Grounding(tuple(steps)))


class PoseOff(_Corrupting):
    name = "pose-off"

    def corrupt(self, result, steps):
        i = next(i for i, s in enumerate(steps) if s.kind == "release")
        x, y, theta = steps[i].object_pose
        steps[i] = replace(steps[i], object_pose=(x + 0.05, y, theta))
        return replace(result, grounding=Grounding(tuple(steps)))


class OffTable(_Corrupting):
    '''A consistent grounding (each pose where the hand puts it) whose first release is 1 m
    beyond the table: the planar backend would call it a motion failure.'''

    name = "off-table"

    def corrupt(self, result, steps):
        i = next(i for i, s in enumerate(steps) if s.kind == "release")
        (hx, hy, ht), (x, y, theta) = steps[i].hand_pose, steps[i].object_pose
        steps[i] = replace(steps[i], hand_pose=(hx + 1.0, hy, ht), object_pose=(x + 1.0, y, theta))
        return replace(result, grounding=Grounding(tuple(steps)))


class ReturnsNone(SamplingGrounder):
    name = "returns-none"

    def ground(self, skeleton, check, deadline):
        return None


class ReturnsDict(SamplingGrounder):
    name = "returns-dict"

    def ground(self, skeleton, check, deadline):
        return {"status": "grounded"}


class NoGrounding(SamplingGrounder):
    name = "no-grounding"

    def ground(self, skeleton, check, deadline):
        return GroundingResult(GroundingStatus.GROUNDED)


class FailedNowhere(SamplingGrounder):
    name = "failed-nowhere"

    def ground(self, skeleton, check, deadline):
        return GroundingResult(GroundingStatus.FAILED, reason="gave up")


class Raises(SamplingGrounder):
    name = "raises"

    def ground(self, skeleton, check, deadline):
        return 1 / 0


class RaisesInInit(SamplingGrounder):
    name = "raises-in-init"

    def __init__(self, problem, task, options, seed):
        raise RuntimeError("cannot start")


class AcceptsAll(MotionBackend):
    '''A motion backend that checks nothing.'''

    name = "accepts-all"

    def check_step(self, world, step):
        return None

    def refine(self, skeleton, grounding, deadline):
        return MotionResult(True)


class SilentFailure(AcceptsAll):
    name = "silent-failure"

    def refine(self, skeleton, grounding, deadline):
        return MotionResult(False, reason="no")


class NamesOnly(SmtPlanner):
    name = "names-only"

    def next_skeleton(self, deadline):
        skeleton = super().next_skeleton(deadline)
        return None if skeleton is None else list(skeleton.names)


class EndsHolding(SmtPlanner):
    '''Its skeleton reaches the goal, then grasps once more: the hand ends full.'''

    name = "ends-holding"

    def next_skeleton(self, deadline):
        from tamp_core.domains import interpret
        from tamp_core.skeleton import Skeleton, apply_effects

        skeleton = super().next_skeleton(deadline)
        if skeleton is None:
            return None
        state = apply_effects(skeleton.steps[-1].state, skeleton.steps[-1].action)
        grasp = next(
            a for a in self.task.actions
            if interpret(a).kind == "grasp" and all((t in state) == v for t, v in a.pre)
        )
        return Skeleton.from_actions(self.task, [*skeleton.names, grasp.name])


class Crashing(Family):
    name = "crashing"

    def generate(self, size, seed, shape="box"):
        raise KeyError("seed")


class NoProblem(Family):
    name = "no-problem"

    def generate(self, size, seed, shape="box"):
        return {"name": "p"}


@hookimpl
def tamp_components():
    return [
        Honest, Empty, Short, WrongAction, PoseOff, OffTable, ReturnsNone, ReturnsDict,
        NoGrounding, FailedNowhere, Raises, RaisesInInit, AcceptsAll, SilentFailure, NamesOnly, EndsHolding, Crashing, NoProblem,
    ]
"""


@pytest.fixture(scope="module")
def bad_registry(tmp_path_factory):
    root = tmp_path_factory.mktemp("bad-components")
    fake_distribution(root, DIST, "bad_components", SOURCE)
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(root))
        yield load_registry()


@pytest.fixture(scope="module")
def op3():
    return op_problem(3, 0)


def _solve(
    problem, registry, grounder: str, motion: str = "planar", planner: str = "smt", progress=None
):
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": planner, "options": {"max_horizon": 8}},
            "grounder": {"name": grounder},
            "feedback": "block",
            "motion": {"name": motion},
        }
    )
    return solve(problem, spec, registry, grounder, timeout_s=60, progress=progress)


def test_an_honest_third_party_grounder_solves(bad_registry, op3):
    """The control: the same base grounder, uncorrupted, gives a valid plan."""
    plan = _solve(op3, bad_registry, "honest")
    assert plan.status == "solved", plan.message
    assert plan.stats.validation_s > 0
    assert plan.stats.total_s >= plan.stats.grounding_s


BROKEN = [
    ("empty", "grounded 0 steps for a skeleton of 6 actions"),
    ("short", "grounded 5 steps for a skeleton of 6 actions"),
    ("wrong-action", "step 0: grounded 'pick(zz)'"),
    ("pose-off", "object_pose"),
    ("returns-none", "ground() returned None, expected a GroundingResult"),
    ("returns-dict", "ground() returned a dict, expected a GroundingResult"),
    ("no-grounding", "returned status 'grounded' without a grounding"),
    ("failed-nowhere", "returned status 'failed' without failed_step"),
    ("raises", "raised ZeroDivisionError in ground(): division by zero"),
    ("raises-in-init", "raised RuntimeError in __init__(): cannot start"),
]


@pytest.mark.parametrize(("name", "reason"), BROKEN, ids=[b[0] for b in BROKEN])
def test_a_broken_grounder_is_an_error_naming_it(bad_registry, op3, name, reason):
    plan = _solve(op3, bad_registry, name)
    assert plan.status == "error"
    assert not plan.actions
    assert "\n" not in plan.message
    assert plan.message.startswith(f"grounder {name!r} ({DIST}) "), plan.message
    assert reason in plan.message


def test_an_object_pose_off_by_5_cm_says_where_the_hand_puts_it(bad_registry, op3):
    plan = _solve(op3, bad_registry, "pose-off")
    assert "is not where 'b" in plan.message or "is not where 'target'" in plan.message
    assert "lands, with the hand at" in plan.message


def test_a_placement_off_the_table_is_the_grounders_error_not_a_motion_failure(bad_registry, op3):
    """Under planar, which checks the table region, such a grounding would become motion
    feedback (blocking a state-action pair) and the solve would go on; it is an error naming
    the grounder instead, whatever the backend."""
    plan = _solve(op3, bad_registry, "off-table")
    assert plan.status == "error" and not plan.actions
    assert plan.message.startswith(f"grounder 'off-table' ({DIST}) step "), plan.message
    assert "m off the table" in plan.message and "places '" in plan.message


@pytest.mark.parametrize("name", ["raises", "raises-in-init"])
def test_an_exception_keeps_its_traceback_for_debugging(bad_registry, op3, name):
    plan = _solve(op3, bad_registry, name)
    assert plan.traceback is not None and "Traceback (most recent call last)" in plan.traceback
    assert "traceback" not in plan.model_dump_json()


def test_a_broken_result_has_no_traceback(bad_registry, op3):
    assert _solve(op3, bad_registry, "short").traceback is None


def test_a_plan_the_validator_rejects_is_an_error_naming_grounder_and_backend(bad_registry, op3):
    """With a backend whose checks accept anything, the sampler grounds OP-3's first skeleton
    with the hand through a blocker: every contract check passes (the poses are consistent),
    and the independent validator still refuses to call the plan solved."""
    lines: list[str] = []
    plan = _solve(op3, bad_registry, "honest", motion="accepts-all", progress=lines.append)
    assert plan.status == "error" and not plan.actions
    assert "rejected by the validator" in lines[-1]  # -v does not first call it solved
    assert not any("solved" in line for line in lines)
    assert plan.message.startswith(f"grounder 'honest' ({DIST}) grounded a plan that ")
    assert f"motion backend 'accepts-all' ({DIST}) accepted" in plan.message
    assert "validator rejects: step 0: hand-clearance: " in plan.message
    assert plan.stats.validation_s > 0


def test_a_crash_is_named_on_the_skeleton_it_happened(bad_registry, op3):
    """Progress (``tamp solve -v``) names the component and the skeleton it failed on."""
    said: list[str] = []
    spec = PipelineSpec.model_validate(
        {
            "task_planner": {"name": "smt"},
            "grounder": {"name": "raises"},
            "motion": {"name": "planar"},
        }
    )
    solve(op3, spec, bad_registry, "raises", timeout_s=60, progress=said.append)
    assert any(
        "on skeleton 1: pick(" in line and f"grounder 'raises' ({DIST}) raised" in line
        for line in said
    ), said


def test_a_motion_failure_without_its_step_is_an_error_naming_the_backend(bad_registry, op3):
    plan = _solve(op3, bad_registry, "honest", motion="silent-failure")
    assert plan.status == "error"
    assert plan.message.startswith(f"motion backend 'silent-failure' ({DIST}) refine() returned")
    assert "without failed_step" in plan.message


def test_a_planner_returning_no_skeleton_object_is_an_error_naming_it(bad_registry, op3):
    plan = _solve(op3, bad_registry, "honest", planner="names-only")
    assert plan.status == "error"
    assert plan.message == (
        f"task planner 'names-only' ({DIST}) next_skeleton() returned a list, expected a Skeleton"
    )


def test_a_skeleton_that_ends_holding_an_object_is_the_planners_error(bad_registry, op3):
    """The PDDL goal does not ask for an empty hand, the validator does: without this check
    the grounder that grounded the skeleton was blamed for the plan the validator rejects."""
    plan = _solve(op3, bad_registry, "honest", planner="ends-holding")
    assert plan.status == "error" and not plan.actions
    assert plan.message.startswith(
        f"task planner 'ends-holding' ({DIST}) next_skeleton() returned a skeleton that ends "
        "holding '"
    ), plan.message


def _pipeline_file(tmp_path, grounder: str):
    path = tmp_path / f"{grounder}.yaml"
    path.write_text(
        "task_planner: {name: smt, options: {max_horizon: 8}}\n"
        f"grounder: {{name: {grounder}}}\nfeedback: block\nmotion: {{name: planar}}\n"
    )
    return path


@pytest.fixture(scope="module")
def op3_file(tmp_path_factory, op3):
    from tamp_core.model import save_problem

    path = tmp_path_factory.mktemp("op3") / "problem.yaml"
    save_problem(op3, path)
    return path


def _tamp(capsys, *argv):
    from tamp_core.cli import main

    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", [n for n, _ in BROKEN])
def test_tamp_solve_reports_a_broken_grounder_in_one_line_without_traceback(
    bad_registry, op3_file, tmp_path, capsys, name
):
    code, out, err = _tamp(
        capsys, "solve", op3_file, "--pipeline", _pipeline_file(tmp_path, name), "--out", tmp_path
    )
    assert code == 1
    first = out.splitlines()[0]
    assert first.startswith(f"op-3-seed0 with {name}: error (grounder {name!r} ({DIST}) ")
    assert "Traceback" not in out + err
    assert '"status": "error"' in (tmp_path / "plan.json").read_text()


@pytest.mark.parametrize(
    "how", [("--traceback", "solve"), ("solve", "--traceback"), ("TAMP_DEBUG=1", "solve")]
)
def test_traceback_shows_where_a_grounder_raised(
    bad_registry, op3_file, tmp_path, capsys, monkeypatch, how
):
    argv = [a for a in how if "=" not in a]
    if "TAMP_DEBUG=1" in how:
        monkeypatch.setenv("TAMP_DEBUG", "1")
    argv += [op3_file, "--pipeline", _pipeline_file(tmp_path, "raises"), "--out", tmp_path]
    code, out, err = _tamp(capsys, *argv)
    assert code == 1
    assert "Traceback (most recent call last)" in err
    assert "return 1 / 0" in err and "ZeroDivisionError: division by zero" in err


def test_without_traceback_a_raising_grounder_says_how_to_see_it(
    bad_registry, op3_file, tmp_path, capsys
):
    code, out, err = _tamp(
        capsys,
        "solve",
        op3_file,
        "--pipeline",
        _pipeline_file(tmp_path, "raises-in-init"),
        "--out",
        tmp_path,
    )
    assert code == 1 and "Traceback" not in err
    assert err.strip() == "rerun with --traceback (or TAMP_DEBUG=1) for the traceback"


def test_verbose_names_the_component_and_the_skeleton(bad_registry, op3_file, tmp_path, capsys):
    code, out, err = _tamp(
        capsys,
        "solve",
        op3_file,
        "--pipeline",
        _pipeline_file(tmp_path, "short"),
        "--out",
        tmp_path,
        "-v",
    )
    assert code == 1
    line = next(line for line in err.splitlines() if " error on skeleton " in line)
    actions = line.split(": ", 1)[1].split(", ")
    assert len(actions) == 6 and actions[-1] == "place(target)", line
    assert f"\n  grounder 'short' ({DIST}) grounded 5 steps for a skeleton of 6 actions" in err


@pytest.mark.parametrize(
    ("family", "reason"),
    [
        ("crashing", "raised KeyError in generate(): 'seed'"),
        ("no-problem", "generate() returned a dict, expected a Problem"),
    ],
)
def test_tamp_generate_names_a_broken_family(bad_registry, tmp_path, capsys, family, reason):
    code, out, err = _tamp(capsys, "generate", family, "--seed", 0, "-o", tmp_path / "p.yaml")
    assert code == 1 and "Traceback" not in err
    [line] = err.strip().splitlines()
    assert line.startswith(f"tamp: error: family {family!r} ({DIST}) {reason}")


@pytest.fixture(scope="module")
def op3_grounded(op3):
    """A skeleton of OP-3 and its grounding, as the real loop gives them."""
    from tamp_core.domains import ground

    plan = solve(op3, "smp2")
    task = ground(op3)
    skeleton = Skeleton.from_actions(task, [a.name for a in plan.actions])
    steps = tuple(a.grounded() for a in plan.actions)
    return skeleton, Grounding(steps, objective=1.0)


@pytest.mark.parametrize(
    ("objective", "bound", "reason"),
    [
        (1.0, 1.5, "exceeds its objective"),
        (None, 0.5, "a bound but no objective"),
        (1.0, float("nan"), "expected a finite number"),
        (1.0, "0.5", "expected a finite number"),
    ],
)
def test_a_grounding_bound_above_its_objective_or_alone_breaks_the_contract(
    op3, op3_grounded, objective, bound, reason
):
    skeleton, grounding = op3_grounded
    bad = replace(grounding, objective=objective, bound=bound)
    with pytest.raises(ContractError, match=reason):
        check_grounding(bad, skeleton, op3)
    check_grounding(replace(grounding, bound=0.5), skeleton, op3)  # a bound below is fine
