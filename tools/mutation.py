"""Mutation testing of the core's promises with mutmut (``docs/reliability.md``, "Mutation testing").

    python tools/mutation.py PROFILE [--jobs N] [--min-score PERCENT] [--fresh] [--list]
        [--verify [--verify-with TESTS ...]]

A profile names the modules to mutate and the tests that mirror them (``PROFILES`` below). Each
profile runs in a folder of its own, ``.mutation/PROFILE`` (ignored by git and ruff), holding
links to ``tamp_core`` and ``tests`` and a ``pyproject.toml`` with this profile's
``[tool.mutmut]``; mutmut copies the sources into ``mutants/`` there and never touches the
working tree. Results are kept, so a second run only tries mutants whose code or tests changed
(``--fresh`` starts over).

The score is killed / (mutants - equivalent): a mutant counts as killed when a test fails or
times out under it, and ``EQUIVALENT`` lists, by function and mutated line, the mutants that
change no behaviour (each with its reason). A surviving mutant is printed with its diff. With
``--min-score`` the command fails (exit 1) when a module's score is below it.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from fnmatch import fnmatch
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / ".mutation"


@dataclass(frozen=True)
class Profile:
    modules: tuple[str, ...]
    """Files under tamp_core to mutate."""
    tests: tuple[str, ...]
    """The tests (pytest arguments) that mirror them."""
    skip_lines: tuple[str, ...] = ()
    """Regular expressions of source lines not to mutate (mutmut's do_not_mutate_patterns)."""
    disable: tuple[str, ...] = ()
    """mutmut mutation types not to make."""
    functions: tuple[str, ...] = ()
    """Only the mutants of these functions (mutmut's names, globs allowed); all when empty."""
    links: tuple[str, ...] = field(default=("tamp_core", "tests"))


QUICK_RULES = ("placement", "reaches_above", "step_bases", "stacking")
QUICK_VALIDATE = ("_same_pose", "_pose_defect", "replay_hand")
QUICK_PLANS = (
    "the_base_plan_is_valid",
    "the_hand_is_at_the_object_within_1e_6_on_each_axis",
    "object_pose_at_a_grasp_is_the_pose_modulo_2pi",
    "object_pose_at_a_release_box",
    "a_recorded_object_pose_is_the_replayed_one_within_1e_6",
    "a_released_object_pose_theta_within_1e_6",
    "a_hand_theta_is_a_quarter_turn_within_1e_6",
    "hand_turns_count_as_whole_quarter_turns",
    "a_pose_with_a_non_finite_number_is_an_action_violation",
    "poses_are_bounded_by_1e3_m_and_1e6_rad",
    "a_hand_theta_is_bounded_by_1e6_rad",
    "a_released_object_clashes_with_a_top_more_than_1e_6_above_its_base",
    "footprints_overlap_by_a_depth_of_more_than_1e_6",
    "a_top_blocks_a_primitive_when_more_than_1e_6_above_it",
    "a_stacked_object_is_centred_within_1e_6",
    "an_object_is_grasped_once_nothing_stands_on_it",
    "an_object_is_not_grasped_while_something_stands_on_it",
    "nothing_is_stacked_onto_an_object_something_stands_on",
    "a_release_sticks_out_of_the_table_by_at_most_1e_6",
    "nothing_is_released_under_an_overhang_where_a_start_may_be",
    "exactly_1e_6_off_is_within_the_tolerance",
)

HAND_MADE = ("tests/test_rules.py", "tests/test_validate_rules.py")

# the loop's tests but three that each take seconds and decide nothing the others do not: a
# dozen hypothesis solves (the in-process solves below reach every path they do), the same
# plan in two fresh processes (z3's contexts, not the loop), and tamp solve end to end (the
# cli profile's); the loop's outcomes on a fake clock first, the fastest to fail
LOOP_TESTS = (
    "tests/test_loop_outcomes.py",
    "tests/test_loop.py",
    "tests/test_supervise.py",
    "tests/test_loop_incumbent.py",
    "--deselect=tests/test_loop.py::test_every_solved_plan_validates",
    "--deselect=tests/test_loop.py::test_a_plan_does_not_depend_on_earlier_solves_in_the_process",
    "--deselect=tests/test_supervise.py::"
    "test_tamp_solve_writes_the_timeout_plan_of_a_stopped_grounder",
)

# the command's own logic: not _parser (every test of the command goes through it, so each of
# its mutants, most of them help texts, would cost the whole of the command's tests; a flag's
# name and type are exercised by each test that passes it), nor what draws, replays in physics
# or writes a plugin (cmd_show, show_html, write_html, render_3d, execute_in_physics, cmd_new:
# tests/viz, the sapien plugin's tests and tests/test_scaffold.py test those)
CLI_FUNCTIONS = (
    *(
        f"x_{f}"
        for f in (
            "main",
            "_silence_stdout",
            "debugging",
            "cmd_plugins",
            "cmd_generate",
            "_density",
            "_generated",
            "cmd_solve",
            "_gap",
            "_summary",
            "_summary_lines",
            "cmd_validate",
            "_forget_the_current_folder",
        )
    ),
    "xǁ_EscapingFormatterǁ*",
    "xǁ_progressǁ*",
)

PROFILES = {
    "rules": Profile(("rules.py",), HAND_MADE),
    "validate": Profile(("validate.py",), (*HAND_MADE, "tests/test_validate.py")),
    "loop": Profile(("loop.py",), LOOP_TESTS),
    "cli": Profile(
        ("cli.py",),
        ("tests/test_cli_outcomes.py", "tests/test_cli.py", "tests/test_cli_escapes.py"),
        functions=tuple(f"tamp_core.cli.{f}__mutmut_*" for f in CLI_FUNCTIONS),
    ),
    # the loop's incumbent alone (docs: concepts, Incumbents), against its own tests: its
    # functions, not the loop's that it changed (the loop profile tries those with theirs)
    # and the greedy search's own poses, the grounding held when the grounder stops short
    "incumbent": Profile(
        ("loop.py", "greedy.py"),
        (
            "tests/test_loop_incumbent.py",
            # the greedy's tests that need no solver (its grounding through opt is the loop's)
            *(
                f"tests/test_greedy.py::test_{name}"
                for name in (
                    "it_covers_rearrangements_only",
                    "a_greedy_skeleton_reaches_the_goal_and_each_object_ends_at_its_goal_once",
                    "the_greedy_search_own_poses_are_a_plan_the_validator_accepts",
                    "the_greedy_poses_turn_an_object_by_the_quarter_turns_to_its_goal",
                    "the_searches_take_turns_each_with_its_share_of_the_time",
                    "a_cycle_is_broken_by_a_park",
                    "the_free_offsets_are_those_clear_of_every_other_footprint",
                    "the_moves_left_after_a_move_are_those_of_the_state_it_makes",
                    "the_grid_leaves_out_only_the_rim_where_no_object_fits",
                    "no_time_means_no_skeleton",
                )
            ),
        ),
        functions=tuple(
            f"tamp_core.loop.{f}__mutmut_*"
            for f in (
                "xǁ_Runǁseek_incumbent",
                "xǁ_Runǁ_incumbent",
                "x__grounder_stopped",
                "x__unproven",
                "x__held_plan",
                "x__holding",
            )
        )
        + tuple(
            f"tamp_core.greedy.{f}__mutmut_*"
            for f in (
                "xǁRearrangementǁgrounding",
                "x__step",
                "x_greedy_rearrangement",
                "x__portfolio",
                "xǁ_Searchǁ_insets",
                "xǁ_Searchǁ_left",
                "xǁ_Searchǁ_free",
                "xǁ_Searchǁ_block",
            )
        ),
    ),
    # a forked child beside the parent's work, and a race of children (the race of two SCIP
    # settings runs on the one, the race of CP-SAT's decision and the proof on the other)
    "forked": Profile(
        ("supervise.py",),
        tuple(
            f"tests/test_supervise.py::test_a_forked_child_{name}"
            for name in (
                "answers_while_the_parent_works",
                "that_raises_or_dies_answers_nothing",
                "not_needed_is_stopped_and_collected",
            )
        )
        + tuple(
            f"tests/test_supervise.py::test_a_race_{name}"
            for name in (
                "ends_at_the_first_final_answer_and_stops_the_others",
                "without_a_final_answer_has_every_answer",
                "past_its_time_stops_every_racer",
            )
        ),
        functions=(
            "tamp_core.supervise.xǁForkedǁ*__mutmut_*",
            "tamp_core.supervise.x__fork__mutmut_*",
            "tamp_core.supervise.x_first_final__mutmut_*",
        ),
    ),
    "files": Profile(("files.py",), ("tests/test_files.py", "tests/test_files_writes.py")),
    "contracts": Profile(("contracts.py",), ("tests/test_contracts.py",)),
    # CI's short pass (make mutation-quick): the geometric rules and the validator's checks of
    # recorded poses, against the hand-made plans that test them directly (no solver, and of
    # test_validate_rules.py only the plans the rules or the pose checks decide)
    "quick": Profile(
        ("rules.py", "validate.py"),
        (
            "tests/test_rules.py",
            "--deselect=tests/test_rules.py::test_validator_rejects_grasping_a_covered_block",
            "--deselect=tests/test_rules.py::test_validator_rejects_a_stack_off_its_support",
            *(f"tests/test_validate_rules.py::test_{name}" for name in QUICK_PLANS),
        ),
        # a call with an argument left out is a TypeError the first test meets: the full
        # profiles make those mutants, this pass keeps its time for the others
        disable=("argument.removal",),
        functions=tuple(
            [f"tamp_core.rules.x_{f}__mutmut_*" for f in QUICK_RULES]
            + [f"tamp_core.validate.x_{f}__mutmut_*" for f in QUICK_VALIDATE]
        ),
    ),
}

EXACTLY_1E_6 = (
    "no input makes how far a footprint sticks out exactly 1e-6 m in doubles: the difference of "
    "two coordinates is a multiple of their unit in the last place, which 1e-6 is not for "
    "coordinates of 2^-19 m and more, and a table's or a goal region's edge and a primitive's "
    "side both that near 0 would make a primitive below the 1e-5 m bound"
)

ON_AT_A_RELEASE = (
    "check_step reads `on` at a release only (step_bases, stacking): a grasp's is ignored"
)
VALIDATE_TASK = (
    "validate() grounds the problem itself when given no task: the same task the loop passes"
)
STOPPED_NAMES = (
    "solve_supervised names the plan's problem and pipeline after every path, this one too"
)

ONE_LENGTH = (
    "a rearrangement's skeleton is made of its moves' actions, two a move: the moves, the "
    "picks and the places always have one length"
)

NO_FORK_ONLY = "the value before fork is read only where fork does not exist (not on Linux)"
ONE_WAY = "each end of the pipe is used one way only: its readable/writable flag refuses nothing"
EQUIVALENT: dict[tuple[str, str], str] = {
    ("xǁForkedǁ__init__", "self._conn: Connection | None = ''"): NO_FORK_ONLY,
    ("xǁForkedǁ__init__", "self._pid = None"): NO_FORK_ONLY,
    ("xǁForkedǁ__init__", "self._pid = 1"): NO_FORK_ONLY,
    **{
        ("x__fork", f"_child(work, Connection(write_fd{flag}))"): ONE_WAY
        for flag in ("", ", readable=None", ", readable=True")
    },
    **{
        ("x__fork", f"return (pid, Connection(read_fd{flag}))"): ONE_WAY
        for flag in ("", ", writable=None", ", writable=True")
    },
    ("xǁForkedǁanswer", "return cast(None, payload) if kind == 'done' else None"): (
        "typing.cast does nothing at run time"
    ),
    ("x_first_final", "if answers[i] is not None and final(cast(None, answers[i])):"): (
        "typing.cast does nothing at run time"
    ),
    ("x_first_final", "while running and time.monotonic() <= kill_at:"): (
        "the monotonic clock is never read exactly at kill_at"
    ),
    ("x_first_final", "if done:"): (
        "the pause only paces the polling: without it the loop polls without rest, and the "
        "answers are the same"
    ),
    **{
        (
            "xǁRearrangementǁgrounding",
            f"for move, pick, place in zip(self.moves, picks, places{strict}):",
        ): ONE_LENGTH
        for strict in ("", ", strict=None", ", strict=False")
    },
    (
        "xǁ_Runǁ_incumbent",
        "plan = _validated(self, grounding, refined.trajectories, grounded_by, note, final=None)",
    ): "final is read as a truth value: None is False",
    ("xǁ_Runǁseek_incumbent", "if time.monotonic() >= self.deadline:"): (
        "the monotonic clock is never read exactly at the deadline"
    ),
    (
        "x_check_world_step",
        "return check_step(problem, world.poses, step.object, step.kind, step.hand_pose, "
        "step.object_pose, step.step, support=world.support, on=support_in(step.location) "
        "if step.kind == 'release' or True else None)",
    ): ON_AT_A_RELEASE,
    ("x_placement", "if sticking_out >= TOLERANCE_M:"): EXACTLY_1E_6,
    ("x__region_goal", "if out is None or out < TOLERANCE_M:"): EXACTLY_1E_6,
    ("x__geometry", "on = support_in(role.location) if role.kind == 'release' or True else None"): (
        ON_AT_A_RELEASE
    ),
    (
        "x_check_step",
        "violations = stacking(None, poses, support, obj, kind, hand_pose, on, step)",
    ): "stacking() does not read its problem argument",
    (
        "x_solve_supervised",
        "plan = Plan(problem='XXXX', pipeline='', status='error', message=str(died))",
    ): STOPPED_NAMES,
    (
        "x_solve_supervised",
        "plan = Plan(problem='', pipeline='XXXX', status='error', message=str(died))",
    ): STOPPED_NAMES,
    (
        "x__validated",
        "def f(run: _Run, grounding: Grounding, trajectories: tuple[object, ...] | None, "
        "grounded_by: str, note: str='XXXX') -> Plan:",
    ): "the one caller, _iterate, always passes note",
    ("x__validated", "violations = validate(run.problem, plan, None)"): VALIDATE_TASK,
    ("x__validated", "violations = validate(run.problem, plan)"): VALIDATE_TASK,
    **{
        ("xǁ_Runǁlearn", line): (
            "the default is never read: every grounder has proves_infeasibility (Grounder's "
            "False), and a motion failure reaches it with proven False, which ends the and"
        )
        for line in (
            "proven = proven and getattr(type(getattr(self.parts, field)), "
            "'proves_infeasibility', True)",
            "proven = proven and getattr(type(getattr(self.parts, field)), "
            "'proves_infeasibility', None)",
            "proven = proven and getattr(type(getattr(self.parts, field)), 'proves_infeasibility')",
        )
    },
    **{
        ("xǁ_Runǁlearn", f"if not getattr(type(self.parts.task_planner), 'stays'{default}):"): (
            "the default is never read: every task planner has stays (TaskPlanner's False)"
        )
        for default in (", None", ", True", "")
    },
    ("x__forward_logs", "logger.propagate = None"): (
        "logging reads propagate as a truth value: None stops a record as False does"
    ),
    **{
        ("x_cmd_solve", f"spec, label = load_pipeline(args.pipeline{none})"): (
            "load_pipeline loads the installed plugins when given no registry: the command's "
            "own registry is that same load_registry()"
        )
        for none in (", None", "")
    },
    (
        "x_cmd_solve",
        "write_html(problem, plan, html, spec.motion, registry, None, str(args.out / 'plan.json'))",
    ): (
        "plan_arm passes the pipeline only to the registry's look-up of the backend, whose "
        "error it shows without the file, and to its options, which load_pipeline checked"
    ),
    (
        "x_debugging",
        "return bool(getattr(args, 'traceback', None)) or os.environ.get('TAMP_DEBUG', '')"
        ".strip() not in ('', '0')",
    ): "bool() of the default: None is False as False is",
    (
        "x_solve_supervised",
        "return solve(problem, spec, registry, None, timeout_s, send, source, started=started, "
        "checkpoint=send)",
    ): "the parent names the plan's pipeline by its label whatever the child's solve called it",
    (
        "x_solve_supervised",
        "registry = registry if registry is not None or True else load_registry()",
    ): (
        "a registry left None is loaded where it is used, by load_pipeline and by the "
        "child's solve: the same installed plugins"
    ),
    **{
        (function, "say = progress or (lambda _msg: 0)"): (
            "what the progress callback returns is never read"
        )
        for function in ("x_solve", "x_solve_supervised")
    },
    **{
        (
            "x__stopped",
            f"return Plan(problem='{problem}', pipeline='{pipeline}', status='timeout', "
            "message=message, stats=stats)",
        ): STOPPED_NAMES
        for problem, pipeline in (("XXXX", ""), ("", "XXXX"))
    },
    **{
        (
            "x__finish",
            f"return Plan(problem='{problem}', pipeline='{pipeline}', status=status, "
            "message=message, actions=actions, stats=stats, learnt=learnt)",
        ): "solve names the plan's problem and pipeline after the loop, on every path"
        for problem, pipeline in (("XXXX", ""), ("", "XXXX"))
    },
    ("xǁPhaseClockǁ__init__", "self._mark = None"): (
        "_mark is read only while a phase runs, and entering the first phase sets it"
    ),
    ("xǁ_Runǁ__init__", "self.skeleton: Skeleton | None = ''"): (
        "_iterate sets it to None before any call into a component, the first thing that can fail"
    ),
}
"""(mangled function, the mutated line as :func:`mutated_line` shows it) -> why the mutant
changes no behaviour; docs/reliability.md groups them."""

UNREACHABLE: dict[tuple[str, str], str] = {
    (
        "x_validate",
        "out.append(Violation('hand-orientation', n, (), f'the end cannot be replayed: {err}'))",
    ): (
        "a guard no plan reaches: the end reads the poses of the goal objects as their last "
        "releases left them, and _geometry computed each of those poses at the release, where "
        "the same ValueError stops the replay first; an object never released is not at its "
        "goal, which _symbolic reports before any replay"
    ),
}
"""(mangled function, an original line) -> why no input reaches it: its every mutant is
equivalent."""


def prepare(name: str, profile: Profile, fresh: bool) -> Path:
    work = WORK / name
    if fresh and work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True, exist_ok=True)
    for link in profile.links:
        path = work / link
        if not path.is_symlink():
            path.symlink_to(ROOT / link)
    config = {
        "source_paths": ["tamp_core"],
        "only_mutate": [f"tamp_core/{m}" for m in profile.modules],
        "pytest_add_cli_args_test_selection": list(profile.tests),
        # one process per mutant: no xdist, no cache written into the copied tests
        "pytest_add_cli_args": ["-p", "no:xdist", "-p", "no:cacheprovider"],
        "do_not_mutate_patterns": list(profile.skip_lines),
        "disable_mutation_types": list(profile.disable),
        "use_git_change_detection": False,
    }
    lines = ["", "[tool.mutmut]"]
    lines += [f"{key} = {json.dumps(value)}" for key, value in config.items()]
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8") + "\n".join(lines) + "\n"
    target = work / "pyproject.toml"
    if not target.exists() or target.read_text(encoding="utf-8") != text:
        target.write_text(text, encoding="utf-8")
    return work


def run(work: Path, profile: Profile, jobs: int) -> int:
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", HYPOTHESIS_PROFILE="ci")
    command = [sys.executable, "-m", "mutmut", "run", "--max-children", str(jobs)]
    command += profile.functions
    with open(work / "run.log", "w", encoding="utf-8") as log:
        done = subprocess.run(command, cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT)
    return done.returncode


def mutant_sources(path: Path) -> dict[str, dict[str, str]]:
    """Per mangled function, its original (``orig``) and each mutant's source (by number)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: dict[str, dict[str, str]] = {}
    nodes = [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)]
    for node in nodes:
        head, sep, tail = node.name.partition("__mutmut_")
        if sep:
            node.name = "f"
            out.setdefault(head, {})[tail] = ast.unparse(node)
    return out


def mutated_line(sources: dict[str, str], number: str) -> tuple[str, str]:
    """The first line of the original that the mutant changes, and what it becomes (empty when
    the mutant deletes it)."""
    a, b = sources["orig"].splitlines(), sources[number].splitlines()
    matcher = difflib.SequenceMatcher(a=a, b=b, autojunk=False)
    for tag, i1, _, j1, j2 in matcher.get_opcodes():
        if tag != "equal":
            return a[i1].strip() if i1 < len(a) else "", b[j1].strip() if j1 < j2 else ""
    return "", ""


@dataclass
class Tally:
    total: int = 0
    killed: int = 0
    equivalent: int = 0
    wording: list[tuple[str, str]] = field(default_factory=list)
    survived: list[tuple[str, str]] = field(default_factory=list)
    not_checked: int = 0

    @property
    def score(self) -> float:
        """Killed, of the mutants that change a behaviour (neither equivalent nor wording)."""
        scored = self.total - self.equivalent - len(self.wording)
        return 100.0 * self.killed / scored if scored else 100.0


def is_wording(original: str, mutated: str) -> bool:
    """Whether the mutant only rewrites the words of a message or a help text: a string with a
    space in it wrapped in ``XX`` or put in another case. (An identifier has no space: a rule's
    name, a flag, a field; a mutant of one is a behaviour.)"""
    for a, b in zip(ast.walk(ast.parse(original)), ast.walk(ast.parse(mutated)), strict=False):
        if isinstance(a, ast.Constant) and isinstance(b, ast.Constant) and a.value != b.value:
            same = b.value in (f"XX{a.value}XX", str(a.value).upper(), str(a.value).lower())
            return isinstance(a.value, str) and " " in a.value.strip() and same
    return False


KILLED = {1, 3, 36, 24, -24, 152, 255}  # a test failed, pytest's internal error, a timeout


def tally(work: Path, profile: Profile) -> dict[str, Tally]:
    out = {}
    for module in profile.modules:
        mutated = work / "mutants" / "tamp_core" / module
        meta = json.loads(mutated.with_name(module + ".meta").read_text(encoding="utf-8"))
        sources = mutant_sources(mutated)
        t = Tally()
        for key, code in sorted(meta["exit_code_by_key"].items()):
            if profile.functions and not any(fnmatch(key, f) for f in profile.functions):
                continue
            function, _, number = key.rpartition(".")[2].partition("__mutmut_")
            before, line = mutated_line(sources[function], number)
            t.total += 1
            if code in KILLED:
                t.killed += 1
            elif (function, line) in EQUIVALENT or (function, before) in UNREACHABLE:
                t.equivalent += 1
            elif code is None:
                t.not_checked += 1
                t.survived.append((key, f"[not checked] {line}"))
            elif _parses(before) and _parses(line) and is_wording(before, line):
                t.wording.append((key, line))
            else:
                t.survived.append((key, line if code == 0 else f"[exit {code}] {line}"))
        out[module] = t
    return out


def verify(
    work: Path, profile: Profile, survivors: list[str], tests: list[str] | None = None
) -> list[str]:
    """The survivors that the tests as they are now still let live: each is run against the
    profile's tests, or ``tests`` (pytest arguments: a survivor already lived through the
    others), the working tree's copied over mutmut's copy, the way mutmut runs it, in its
    copy of the sources with MUTANT_UNDER_TEST naming it."""
    mutants = work / "mutants"
    shutil.copytree(ROOT / "tests", mutants / "tests", dirs_exist_ok=True)
    alive = []
    for name in survivors:
        env = dict(os.environ, MUTANT_UNDER_TEST=name, HYPOTHESIS_PROFILE="ci")
        command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:xdist"]
        command += ["-p", "no:cacheprovider", "--rootdir=.", *(tests or profile.tests)]
        done = subprocess.run(command, cwd=mutants, env=env, capture_output=True)
        if done.returncode == 0:
            alive.append(name)
        print(f"  verified {name}: {'survives' if done.returncode == 0 else 'killed'}")
    return alive


def _parses(line: str) -> bool:
    try:
        ast.parse(line)
    except SyntaxError:
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("profile", choices=sorted(PROFILES))
    parser.add_argument("--jobs", type=int, default=1, help="mutants tried at once (default 1)")
    parser.add_argument("--min-score", type=float, help="fail below this score, in percent")
    parser.add_argument("--fresh", action="store_true", help="forget earlier results")
    parser.add_argument("--list", action="store_true", help="only report the last run")
    parser.add_argument("--wording", action="store_true", help="also list wording mutants")
    parser.add_argument(
        "--verify", action="store_true", help="run each survivor against the tests as they are"
    )
    parser.add_argument(
        "--verify-with",
        action="append",
        metavar="TESTS",
        help="with --verify: run the survivors against these tests only (repeatable)",
    )
    args = parser.parse_args(argv)
    profile = PROFILES[args.profile]
    work = prepare(args.profile, profile, args.fresh)
    start = time.monotonic()
    if not args.list:
        code = run(work, profile, args.jobs)
        if code != 0:
            print((work / "run.log").read_text(encoding="utf-8")[-4000:], file=sys.stderr)
            print(f"mutation: mutmut failed (exit {code}), see {work / 'run.log'}", file=sys.stderr)
            return 2
    failed = False
    tallies = tally(work, profile)
    if args.verify:
        for t in tallies.values():
            # a mutant mutmut has not run yet stays so: verifying is for survivors
            survivors = [key for key, line in t.survived if not line.startswith("[not checked]")]
            alive = set(verify(work, profile, survivors, args.verify_with))
            t.killed += len(survivors) - len(alive)
            t.survived = [(k, line) for k, line in t.survived if k in alive or k not in survivors]
    for module, t in tallies.items():
        for key, line in t.wording if args.wording else ():
            print(f"  wording {key}: {line}")
        for key, line in t.survived:
            print(f"  survived {key}: {line}")
        print(
            f"mutation: tamp_core/{module}: {t.total} mutants, {t.killed} killed, "
            f"{len(t.survived)} survived ({t.not_checked} not checked), {t.equivalent} "
            f"equivalent, {len(t.wording)} wording: score {t.score:.1f} % "
            f"({100.0 * t.killed / max(t.total, 1):.1f} % of all)"
        )
        if args.min_score is not None and t.score < args.min_score:
            print(
                f"mutation: tamp_core/{module} scores below {args.min_score:g} %", file=sys.stderr
            )
            failed = True
    print(f"mutation: profile {args.profile} in {time.monotonic() - start:.0f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
