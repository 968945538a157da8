"""Deadlines a component cannot ignore: the supervised solve and the child process under it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tamp_core import supervise
from tamp_core.errors import InputError
from tamp_core.loop import solve_supervised
from tamp_core.pipeline import PipelineSpec, load_pipeline
from tamp_core.roles import Grounder
from tamp_core.testing import registry_of
from tamp_core.validate import validate
from tests.conftest import op_problem

GRACE_S = 0.5


class SleepyGrounder(Grounder):
    """A grounder that never looks at its deadline: it sleeps, in C, for ever."""

    name = "sleepy"

    def ground(self, skeleton, check_step, deadline):
        while True:
            time.sleep(3600)


def _spec(grounder: str) -> PipelineSpec:
    spec, _label = load_pipeline("smp2")
    return PipelineSpec.model_validate({**spec.model_dump(), "grounder": {"name": grounder}})


@pytest.fixture(scope="module")
def sleepy_registry():
    return registry_of(SleepyGrounder, "smt", "planar")


def test_a_grounder_that_sleeps_for_ever_is_stopped_past_the_grace(sleepy_registry):
    """The plan is a timeout that names the grounder, with the time it took charged to
    grounding (the grounder never returns, so the solve ended only because it was killed)."""
    problem = op_problem(3, 0)
    plan = solve_supervised(
        problem, _spec("sleepy"), sleepy_registry, "sleepy", 8.0, grace_s=GRACE_S
    )
    assert plan.status == "timeout" and not plan.actions
    assert "'sleepy'" in plan.message and "in ground()" in plan.message
    assert "stopped" in plan.message
    assert plan.stats.skeletons == 1
    assert plan.stats.grounding_s > plan.stats.task_planning_s
    assert (plan.problem, plan.pipeline) == (problem.name, "sleepy")


def test_a_supervised_solve_is_the_solve(registry):
    """What the child sends back is the plan itself: solved, validated, with its stats."""
    problem = op_problem(3, 0)
    plan = solve_supervised(problem, "smp2", registry, timeout_s=60.0)
    assert plan.status == "solved"
    assert validate(problem, plan) == []
    assert plan.pipeline == "smp2" and plan.problem == problem.name


def test_progress_lines_reach_the_parent(registry):
    lines: list[str] = []
    solve_supervised(op_problem(3, 0), "smp2", registry, timeout_s=60.0, progress=lines.append)
    assert any("solved" in line for line in lines)


def test_an_exception_in_the_child_is_raised_in_the_parent():
    def work(_send):
        raise KeyError("from the child")

    with pytest.raises(KeyError, match="from the child"):
        supervise.supervised(work, time.monotonic() + 30, lambda _note: None)


def test_bad_input_found_in_the_child_is_bad_input_here(sleepy_registry):
    """An option the component does not have is an InputError in the parent (exit 2)."""
    spec, _label = load_pipeline("smp2")
    spec = PipelineSpec.model_validate(
        {**spec.model_dump(), "grounder": {"name": "sleepy", "options": {"mode": 1}}}
    )
    with pytest.raises(InputError, match="grounder.options.mode"):
        solve_supervised(op_problem(3, 0), spec, sleepy_registry, timeout_s=30.0)


def test_a_child_that_dies_is_reported():
    def work(_send):
        os.kill(os.getpid(), signal.SIGKILL)

    with pytest.raises(supervise.Died, match="SIGKILL"):
        supervise.supervised(work, time.monotonic() + 30, lambda _note: None)


def test_notes_arrive_in_order_before_the_answer():
    notes: list[object] = []

    def work(send):
        for i in range(5):
            send(i)
        return "answer"

    assert supervise.supervised(work, time.monotonic() + 30, notes.append) == "answer"
    assert notes == [0, 1, 2, 3, 4]


def test_the_child_dies_with_its_parent(tmp_path: Path):
    """A parent killed by SIGKILL (no handler runs) leaves no child: the child asked Linux for
    the parent-death signal."""
    pid_file = tmp_path / "child.pid"
    script = f"""
import os, time
from tamp_core import supervise
def work(_send):
    open({str(pid_file)!r}, "w").write(str(os.getpid()))
    time.sleep(3600)
supervise.supervised(work, time.monotonic() + 3600, lambda _note: None)
"""
    parent = subprocess.Popen([sys.executable, "-c", script])
    try:
        for _ in range(600):
            if pid_file.exists() and pid_file.read_text():
                break
            time.sleep(0.05)
        child = int(pid_file.read_text())
        parent.kill()
        parent.wait()
        for _ in range(200):
            if not _alive(child):
                break
            time.sleep(0.05)
        assert not _alive(child)
    finally:
        parent.kill()


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, reaped by init soon, counts as ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def test_tamp_solve_writes_the_timeout_plan_of_a_stopped_grounder(
    capsys, monkeypatch, tmp_path: Path, sleepy_registry
):
    """End to end through the CLI: exit 1, a summary naming the timeout, and a plan file of
    status timeout whose message names the component that was stopped."""
    import json

    from tamp_core import plugins
    from tamp_core.cli import main
    from tamp_core.model import save_problem

    monkeypatch.setattr(plugins, "load_registry", lambda *a, **k: sleepy_registry)
    problem = tmp_path / "op3.yaml"
    save_problem(op_problem(3, 0), problem)
    pipeline = tmp_path / "sleepy.yaml"
    spec = _spec("sleepy").model_dump(exclude_defaults=True)
    pipeline.write_text(json.dumps(spec))
    args = ["solve", str(problem), "--pipeline", str(pipeline), "--timeout", "8"]
    assert main([*args, "--out", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert ": timeout" in out
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["status"] == "timeout" and plan["actions"] == []
    assert "'sleepy'" in plan["message"] and "stopped" in plan["message"]


def test_a_solver_that_ran_in_the_parent_still_runs_in_the_child():
    """HiGHS keeps a global pool of worker threads; after a solve in the parent, a fork copies
    the pool's state but not its threads, and the child's solve would wait for them for ever.
    The child drops the pool first."""
    import highspy

    def solve() -> float:
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = 2, 1
        lp.col_cost_ = [-1.0, -1.0]
        lp.col_lower_, lp.col_upper_ = [0.0, 0.0], [3.0, 3.0]
        lp.row_lower_, lp.row_upper_ = [-highspy.kHighsInf], [4.5]
        lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = [0, 1, 2], [0, 0], [1, 1]
        lp.integrality_ = [highspy.HighsVarType.kInteger] * 2
        h.passModel(lp)
        h.run()
        return h.getInfo().objective_function_value

    assert solve() == -4.0  # the pool now exists in this process
    assert supervise.supervised(lambda _send: solve(), time.monotonic() + 60, print) == -4.0


# ---------------------------------------------------------------- Forked: a child beside work


def children() -> set[int]:
    """This process's child processes, running or not yet collected (Linux's
    ``/proc/self/task/*/children``): a test compares them before and after, since a test
    worker may have children of its own."""
    found: set[int] = set()
    for task in Path("/proc/self/task").iterdir():
        found.update(int(pid) for pid in (task / "children").read_text().split())
    return found


def test_a_forked_child_answers_while_the_parent_works():
    before = children()
    child = supervise.Forked(lambda: os.getpid())
    deadline = time.monotonic() + 30
    while not child.ready() and time.monotonic() < deadline:
        time.sleep(0.01)  # the parent's own work
    answer = child.answer()
    assert isinstance(answer, int) and answer != os.getpid()
    assert children() <= before


def test_a_forked_child_that_raises_or_dies_answers_nothing():
    def dies() -> None:
        os.kill(os.getpid(), signal.SIGKILL)

    before = children()
    assert supervise.Forked(lambda: 1 / 0).answer() is None
    assert supervise.Forked(dies).answer() is None
    assert children() <= before


def test_a_forked_child_not_needed_is_stopped_and_collected():
    before = children()
    child = supervise.Forked(lambda: time.sleep(3600))
    asked = time.monotonic()
    assert not child.ready()
    # ready() only looks (a solver's callback asks it between nodes): it never waits, here
    # where waiting would be the child's hour; half a second is no figure of speed
    assert time.monotonic() - asked < 0.5
    assert len(children() - before) == 1
    child.stop()
    assert children() <= before
    assert not child.ready() and child.answer() is None


# ---------------------------------------------------------------- first_final: a race of children


def test_a_race_ends_at_the_first_final_answer_and_stops_the_others():
    """The slow racer would sleep an hour: the race ends once the fast one's final answer
    is in, the slow one answers None, and no child is left."""
    before = children()
    answers = supervise.first_final(
        [lambda: time.sleep(3600), lambda: "proof"],
        lambda a: a == "proof",
        time.monotonic() + 3600,  # only the final answer ends this race
    )
    assert answers == [None, "proof"]
    assert children() <= before


def test_a_race_without_a_final_answer_has_every_answer():
    """Answers that are not final end no race: every one arrives, in the works' order (the
    second racer answers first); one that raises or dies answers None."""

    def dies() -> None:
        os.kill(os.getpid(), signal.SIGKILL)

    def later() -> int:
        time.sleep(0.3)
        return 1

    before = children()
    answers = supervise.first_final(
        [later, lambda: 2, lambda: 1 / 0, dies],
        lambda a: False,
        time.monotonic() + 3600,  # only the last answer ends this race
    )
    assert answers == [1, 2, None, None]
    assert children() <= before


def test_a_race_past_its_time_stops_every_racer():
    """At ``kill_at`` the racers still running are stopped and answer None; an answer that
    came in before stays."""
    before = children()
    answers = supervise.first_final(
        [lambda: time.sleep(3600), lambda: 7], lambda a: a == 0, time.monotonic() + 3.0
    )
    assert answers == [None, 7]
    assert children() <= before


def _under(policy: str, argv: list[str]) -> subprocess.CompletedProcess:
    """``argv`` run by ``chrt`` at real-time ``policy`` (``-f``, ``-r``) priority 1; the test
    is skipped where the kernel or the user may not set it."""
    try:
        done = subprocess.run(
            ["chrt", policy, "1", *argv], capture_output=True, text=True, timeout=60
        )
    except FileNotFoundError:
        pytest.skip("chrt (util-linux) is not installed")
    if "failed to set pid" in done.stderr or "Operation not permitted" in done.stderr:
        pytest.skip("real-time priority is not permitted here")
    return done


@pytest.mark.parametrize("command", ["solve", "bench"])
def test_solve_and_bench_warn_under_fifo_scheduling_and_not_under_round_robin(command, tmp_path):
    """Under SCHED_FIFO no deadline holds (a computing thread keeps its core from the timer
    and the supervisor), so ``tamp solve`` and ``tamp bench`` say so first; round-robin
    shares the core, and they stay silent. Each then fails on its bad argument as it would."""
    from tests.installed import tamp_command

    argv = {
        "solve": [str(tamp_command()), "solve", str(tmp_path / "missing.yaml")],
        "bench": [str(tamp_command()), "bench", "--suite", "nope", "--out", str(tmp_path / "b")],
    }[command]
    fifo, round_robin = _under("-f", argv), _under("-r", argv)
    assert fifo.returncode == round_robin.returncode == 2
    warning = f"tamp: warning: {supervise.SCHEDULING_HAZARD}\n"
    assert fifo.stderr.startswith(warning)
    assert fifo.stderr[len(warning) :] == round_robin.stderr
    assert "warning" not in round_robin.stderr


def test_the_hazard_is_this_process_policy():
    """In the test's own process (ordinary scheduling) there is no hazard; in a child at
    SCHED_FIFO there is."""
    if os.sched_getscheduler(0) == os.SCHED_FIFO:
        pytest.skip("the tests themselves run under SCHED_FIFO")
    assert supervise.scheduling_hazard() is None
    code = "from tamp_core.supervise import scheduling_hazard as h; print(h() is not None)"
    assert _under("-f", [sys.executable, "-c", code]).stdout.strip() == "True"
