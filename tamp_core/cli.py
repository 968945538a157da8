"""The ``tamp`` command: plugins, generate, solve, validate, show, bench.

Exit codes are a contract: 0 solved (or valid), 1 no plan (infeasible, timeout, error) or an
invalid plan, 2 bad input. Bad input is one line on stderr naming the file and the field.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
import traceback
from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from tamp_core.errors import InputError, escaped, escaped_lines
from tamp_core.files import output_dir, output_file

if TYPE_CHECKING:  # the CLI imports rich only where it draws
    from rich.status import Status

EXIT_OK, EXIT_NO_PLAN, EXIT_BAD_INPUT = 0, 1, 2
TRACEBACK_HINT = "rerun with --traceback (or TAMP_DEBUG=1) for the traceback"
EXIT_BROKEN_PIPE = 141
"""Standard output was closed early (``tamp ... | head -1``), as for a process ended by
SIGPIPE: the command's work, its files included, is done up to that point."""


DEADLINE_COMMANDS = ("solve", "bench")
"""The commands whose runs keep a deadline, which warn where the scheduler defeats it."""


def main(argv: Sequence[str] | None = None) -> int:
    started = time.monotonic()  # a solve's timeout counts from here: set-up is part of it
    parser = _parser()
    args = parser.parse_args(argv)
    args.started = started
    args.traceback = debugging(args)
    if args.command in DEADLINE_COMMANDS:
        from tamp_core.supervise import scheduling_hazard

        hazard = scheduling_hazard()
        if hazard is not None:
            print(f"tamp: warning: {hazard}", file=sys.stderr)
    try:
        return args.run(args)
    except InputError as err:
        print(f"tamp: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("tamp: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except Exception as err:  # noqa: BLE001 - a crash is one line unless --traceback
        from tamp_core.contracts import ComponentFailure, one_line

        shown = getattr(err, "traceback", None) or traceback.format_exc()
        if args.traceback:
            print(escaped_lines(shown.rstrip()), file=sys.stderr)
        what = str(err) if isinstance(err, ComponentFailure) else f"{type(err).__name__}: {err}"
        hint = "" if args.traceback else f" ({TRACEBACK_HINT})"
        print(f"tamp: error: {escaped(one_line(what))}{hint}", file=sys.stderr)
        return EXIT_NO_PLAN


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that flushing it at exit raises no second BrokenPipeError."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # not a real file (pytest's capture): nothing to flush
        pass


def debugging(args: argparse.Namespace) -> bool:
    """``--traceback`` (before or after the command) or ``TAMP_DEBUG=1``: show tracebacks."""
    return bool(getattr(args, "traceback", False)) or os.environ.get(
        "TAMP_DEBUG", ""
    ).strip() not in ("", "0")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tamp", description="Task and motion planning in clutter.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("plugins", help="list installed components")
    s.add_argument(
        "-v", "--verbose", action="store_true", help="also each component's options and defaults"
    )
    s.set_defaults(run=cmd_plugins)

    s = sub.add_parser("generate", help="generate a problem of a family")
    s.add_argument("family")
    s.add_argument("--size", type=int, help="required for a family with sizes, such as op")
    s.add_argument("--seed", type=int, required=True)
    s.add_argument("--shape", help="primitive model, e.g. box or circle (default: the family's)")
    s.add_argument(
        "--density",
        type=float,
        help="share of the table the objects cover, for a family with densities (rearrange)",
    )
    s.add_argument("-o", "--output", required=True, type=Path)
    s.set_defaults(run=cmd_generate)

    s = sub.add_parser("solve", help="solve a problem and write DIR/plan.json")
    s.add_argument("problem", type=Path)
    s.add_argument("--pipeline", default="smp2", help="built-in name or pipeline YAML")
    s.add_argument("--timeout", type=float, help="overall timeout in seconds")
    s.add_argument("--out", type=Path, default=Path("."), help="output directory")
    s.add_argument(
        "--render",
        action="store_true",
        help="also write DIR/storyboard.png and DIR/plan.html (the 3-D viewer; and "
        "DIR/animation.gif with a *-sapien pipeline)",
    )
    s.add_argument(
        "--execute", action="store_true", help="replay the plan in the motion backend's physics"
    )
    s.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="print every skeleton tried; -vv also every program a grounder solves",
    )
    s.add_argument(
        "--export-programs",
        type=Path,
        metavar="DIR",
        help="write every grounding program solved to DIR (MPS, LP, index.csv): the "
        "grounder's export_programs option",
    )
    s.set_defaults(run=cmd_solve)

    s = sub.add_parser("validate", help="check a plan against its problem")
    s.add_argument("problem", type=Path)
    s.add_argument("plan", type=Path)
    s.add_argument("--physics", action="store_true", help="also replay it in physics")
    s.add_argument("--pipeline", help="whose motion backend executes (default: the plan's)")
    s.set_defaults(run=cmd_validate)

    s = sub.add_parser("show", help="draw a problem (and a plan as a storyboard, or in 3-D)")
    s.add_argument("problem", type=Path)
    s.add_argument("plan", type=Path, nargs="?")
    s.add_argument("-o", "--output", type=Path, help="a picture (-o, --html or both)")
    s.add_argument(
        "--html", type=Path, metavar="FILE", help="a self-contained 3-D viewer of the plan"
    )
    s.add_argument(
        "--pipeline",
        help="whose motion backend draws the arm in --html (default: the plan's, if built-in, "
        "else opt-iis-sapien)",
    )
    s.add_argument(
        "--3d", dest="three_d", action="store_true", help="render start and goal in 3D (sapien)"
    )
    s.set_defaults(run=cmd_show)

    s = sub.add_parser(
        "new",
        help="write a new plugin distribution to start from: tamp new grounder NAME",
        description="Write an installable plugin distribution with one component NAME: its "
        "pyproject.toml (the tamp_core entry point), the component with a typed options "
        "model, a pipeline YAML that uses it, and tests with the testing kit, all passing "
        "as written.",
    )
    s.add_argument(
        "kind", metavar="KIND", help="grounder, motion (a motion backend) or task-planner"
    )
    s.add_argument("name", metavar="NAME", help="the component's name, e.g. my-lattice")
    s.add_argument(
        "-o",
        "--out",
        type=Path,
        metavar="DIR",
        help="where (default: ./tamp-NAME-grounder, -backend or -planner)",
    )
    s.set_defaults(run=cmd_new)

    from tamp_core.bench.cli import add_bench_parser

    add_bench_parser(sub)
    for parser in (p, *sub.choices.values()):
        parser.add_argument(
            "--traceback",
            action="store_true",
            default=argparse.SUPPRESS,
            help="show the traceback of a component that fails (also: TAMP_DEBUG=1)",
        )
    return p


def cmd_plugins(args: argparse.Namespace) -> int:
    """The registry as a table; exit 1 when a plugin is broken."""
    from tamp_core.catalog import describe_registry
    from tamp_core.plugins import load_registry

    registry = load_registry()
    print(escaped_lines(describe_registry(registry, verbose=args.verbose)))
    for b in registry.broken if args.traceback else ():
        if b.traceback:
            print(escaped(f"traceback of {b.entry_point!r} ({b.distribution}):"), file=sys.stderr)
            print(escaped_lines(b.traceback.rstrip()), file=sys.stderr)
    return EXIT_NO_PLAN if registry.broken else EXIT_OK


def cmd_new(args: argparse.Namespace) -> int:
    """Write the distribution and say what to do with it."""
    from tamp_core.scaffold import new_plugin

    written = new_plugin(args.kind, args.name, args.out)
    root = written[0].parent
    for path in written:
        print(escaped(f"wrote {path}"))
    print(
        escaped(
            f"next: pip install -e {root}; tamp plugins; cd {root} && python -m pytest; "
            f"tamp solve PROBLEM --pipeline {root / (args.name + '.yaml')}"
        )
    )
    return EXIT_OK


def cmd_generate(args: argparse.Namespace) -> int:
    from tamp_core.model import save_problem
    from tamp_core.plugins import load_registry

    entry = load_registry().entry("family", args.family, "tamp generate", "FAMILY")
    family = entry.cls()
    if args.seed < 0:
        raise InputError("tamp generate", "--seed", "expected a non-negative integer")
    if family.sizes is not None and args.size not in family.sizes:
        raise InputError(
            "tamp generate",
            "--size",
            f"family {args.family!r} takes sizes {family.sizes.start}..{family.sizes.stop - 1}",
        )
    if family.sizes is None and args.size is not None:
        raise InputError("tamp generate", "--size", f"family {args.family!r} has no size")
    shape = args.shape or family.shapes[0]
    if shape not in family.shapes:
        raise InputError(
            "tamp generate",
            "--shape",
            f"family {args.family!r} has shapes {', '.join(family.shapes)}",
        )
    density = _density(family, args.family, args.density)
    output_file(args.output, "tamp generate", "-o")
    problem = _generated(entry, family, args.size, args.seed, shape, density)
    save_problem(problem, args.output)
    print(escaped(f"wrote {args.output} ({problem.name}: {len(problem.objects)} objects)"))
    return EXIT_OK


def _density(family, name: str, density: float | None) -> float | None:
    """``--density``, checked against the family's range (exit 2 outside it, or for a family
    that has no density)."""
    if density is None:
        return None
    if family.densities is None:
        raise InputError("tamp generate", "--density", f"family {name!r} has no density")
    low, high = family.densities
    if not low <= density <= high:  # also refuses nan
        raise InputError(
            "tamp generate", "--density", f"family {name!r} takes densities {low}..{high}"
        )
    return density


def _generated(entry, family, size: int | None, seed: int, shape: str, density=None):
    """``family.generate(...)``; a crash or a result that is no problem names the family."""
    from tamp_core.contracts import ComponentFailure
    from tamp_core.model import Problem
    from tamp_core.roles import generate_problem

    try:
        problem: object = generate_problem(family, size, seed, shape, density)  # a plugin's
    except InputError:
        raise
    except Exception as err:  # noqa: BLE001 - reported by name, with its traceback kept
        message = f"raised {type(err).__name__} in generate(): {err}"
        raise ComponentFailure(entry.label, message, traceback.format_exc()) from None
    if not isinstance(problem, Problem):
        kind = type(problem).__name__
        raise ComponentFailure(entry.label, f"generate() returned a {kind}, expected a Problem")
    return problem


def cmd_solve(args: argparse.Namespace) -> int:
    from tamp_core.loop import solve_supervised
    from tamp_core.model import load_problem
    from tamp_core.pipeline import check_timeout, load_pipeline, with_grounder_option
    from tamp_core.plan import save_plan
    from tamp_core.plugins import load_registry

    check_timeout(args.timeout, "tamp solve", "--timeout")
    problem = load_problem(args.problem)
    registry = load_registry()
    spec, label = load_pipeline(args.pipeline, registry)
    output_dir(args.out, "tamp solve", "--out")
    written = ["plan.json"] + (
        ["storyboard.png", "plan.html", "animation.gif"] if args.render else []
    )
    for name in written:
        output_file(args.out / name, "tamp solve", "--out")
    if args.export_programs is not None:
        folder = str(output_dir(args.export_programs, "tamp solve", "--export-programs"))
        spec = with_grounder_option(
            spec, registry, problem, "export_programs", folder, "--export-programs"
        )
    with _progress(args.verbose) as say, _component_log(args.verbose >= 2):
        plan = solve_supervised(
            problem, spec, registry, label, args.timeout, say, args.pipeline, started=args.started
        )
    save_plan(plan, args.out / "plan.json")
    print(_summary(plan, args.out / "plan.json"))
    if plan.traceback is not None:
        print(
            escaped_lines(plan.traceback.rstrip()) if args.traceback else TRACEBACK_HINT,
            file=sys.stderr,
        )
    if args.render and plan.status == "solved":
        from tamp_core.viz import draw_storyboard, undrawable

        why = undrawable(problem, plan)
        if why is None:
            draw_storyboard(problem, plan, args.out / "storyboard.png")
            print(escaped(f"storyboard: {args.out / 'storyboard.png'}"))
        else:
            print(escaped(f"no storyboard: {why[1]}"), file=sys.stderr)
        html = args.out / "plan.html"
        write_html(
            problem, plan, html, spec.motion, registry, args.pipeline, str(args.out / "plan.json")
        )
        render_3d(problem, plan, spec.motion, registry, args.out / "animation.gif", True)
    executed = plan.status == "solved" and args.execute
    if executed and not execute_in_physics(problem, plan, spec.motion, registry, args.pipeline):
        return EXIT_NO_PLAN
    return EXIT_OK if plan.status == "solved" else EXIT_NO_PLAN


def write_html(problem, plan, output: Path, motion, registry, pipeline: str, plan_file: str):
    """Write the HTML viewer (:mod:`tamp_core.viz.viewer`), with the arm when ``motion`` (a
    ComponentRef of ``pipeline``) draws one; False, after one line on stderr, when the viewer's
    three.js is not built here."""
    from tamp_core.viz.viewer import ViewerUnavailable, plan_arm, write_viewer

    arm, why = plan_arm(problem, plan, motion, registry, pipeline, plan_file)
    if why is not None:
        print(escaped(f"no arm in the viewer: {why}"), file=sys.stderr)
    try:
        write_viewer(problem, plan, output, arm)
    except ViewerUnavailable as err:
        print(escaped(f"no HTML viewer: {err}"), file=sys.stderr)
        return False
    print(escaped(f"viewer: {output}"))
    return True


def render_3d(problem, plan, motion, registry, output: Path, animate: bool) -> bool:
    """Draw with the motion backend's renderer (``MotionBackend.render``, in its plugin).

    False, after one line on stderr, when the backend has no renderer or no Vulkan device here.
    """
    from tamp_core.pipeline import component_options
    from tamp_core.roles import RenderUnavailable

    cls = registry.get("motion", motion.name, "pipeline", "motion.name")
    options = component_options(cls, motion, "pipeline", "motion")
    try:
        written = cls.render(problem, options, plan, output, animate)
    except RenderUnavailable as err:
        print(escaped(f"no 3D rendering: {err}"), file=sys.stderr)
        return False
    if written is None:
        if not animate:
            print(
                escaped(f"no 3D rendering: motion backend {motion.name!r} has none"),
                file=sys.stderr,
            )
        return False
    print(escaped(f"{'animation' if animate else '3D picture'}: {written}"))
    return True


def execute_in_physics(problem, plan, motion, registry, source: str) -> bool:
    """Replay ``plan`` with the motion backend ``motion`` (a ComponentRef) and print the report.

    The physics lives in the backend's plugin (``MotionBackend.execute``), so tamp-core keeps
    no simulator dependency; a backend without physics is an input error.
    """
    from tamp_core.pipeline import component_options

    cls = registry.get("motion", motion.name, source, "motion.name")
    options = component_options(cls, motion, source, "motion")
    report = cls.execute(problem, options, plan)
    if report is None:
        raise InputError(
            source,
            "motion.name",
            f"motion backend {motion.name!r} has no physics: use a *-sapien pipeline "
            "(tamp-sim-sapien, pip install -e plugins/sims/sapien)",
        )
    print(escaped(report.summary))
    for line in report.details:
        print(f"  {escaped(line)}")
    return report.ok


def _gap(s) -> str:
    """How far an objective not proven optimal may be from the optimum, when a bound says."""
    if s.objective_optimal is not False or s.objective_bound is None:
        return ""
    from tamp_core.plan import relative_gap

    gap, share = s.objective - s.objective_bound, relative_gap(s.objective, s.objective_bound)
    shown = f" ({share:.1%})" if share is not None else ""
    return f", at most {gap:.4g}{shown} above the optimum (bound {s.objective_bound:.6g})"


def _summary(plan, path: Path) -> str:
    """What ``tamp solve`` prints: every line escaped (:func:`tamp_core.errors.escaped`), since
    the problem's name, the pipeline's (a file's stem), the message and the path are input."""
    return "\n".join(escaped(line) for line in _summary_lines(plan, path))


def _summary_lines(plan, path: Path) -> list[str]:
    s = plan.stats
    lines = [
        f"{plan.problem} with {plan.pipeline}: {plan.status}"
        + (f" ({plan.message})" if plan.message else "")
    ]
    if plan.status == "solved":
        lines.append(
            f"  makespan {s.makespan}, end-effector displacement {s.ee_displacement_m:.3f} m"
            + (f", objective {s.objective:.6g}" if s.objective is not None else "")
            + _gap(s)
        )
    lines.append(
        f"  total {s.total_s:.2f} s: task planning {s.task_planning_s:.2f}, grounding "
        f"{s.grounding_s:.2f}, IIS {s.iis_s:.2f}, motion {s.motion_planning_s:.2f}"
    )
    lines.append(  # DESIGN.md: --timeout covers set-up (grounding the PDDL, the components) too
        f"  set-up {s.setup_s:.2f} s before it; the timeout counts set-up and total together"
    )
    lines.append(f"  {s.skeletons} skeletons, {s.constraints_added} constraints added")
    lines.append(f"  plan: {path}")
    return lines


COMPONENT_LOG = "tamp"
"""The logger whose records ``-vv`` prints: components log under it (the optimization
grounders under ``tamp.grounder.opt``, a line per program they solve); the same name as
:data:`tamp_core.loop.COMPONENT_LOG`, which carries the records out of a supervised solve."""


@contextmanager
def _component_log(on: bool):
    """Components' debug records on stderr while the block runs, if ``on``."""
    if not on:
        yield
        return
    logger = logging.getLogger(COMPONENT_LOG)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_EscapingFormatter("    %(message)s"))
    level, propagate = logger.level, logger.propagate
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
        logger.propagate = propagate


class _EscapingFormatter(logging.Formatter):
    """A component's log record with what is not printable escaped, line by line."""

    def format(self, record: logging.LogRecord) -> str:
        return escaped_lines(super().format(record))


class _progress:
    """Progress on stderr: a live status line on a terminal, every event with --verbose."""

    def __init__(self, verbose: bool) -> None:
        self.verbose = verbose
        self.status: Status | None = None

    def __enter__(self):
        if sys.stderr.isatty() and not self.verbose:
            from rich.console import Console

            self.status = Console(stderr=True).status("planning...")
            self.status.start()
        return self.say

    def say(self, message: str) -> None:
        message = escaped_lines(message)
        if self.verbose:
            print(message, file=sys.stderr, flush=True)
        elif self.status is not None:
            from rich.markup import escape

            self.status.update(escape(message))

    def __exit__(self, *exc) -> None:
        if self.status is not None:
            self.status.stop()


def cmd_validate(args: argparse.Namespace) -> int:
    from tamp_core.model import load_problem
    from tamp_core.plan import check_plan_for, load_plan
    from tamp_core.validate import validate

    problem = load_problem(args.problem)
    plan = load_plan(args.plan)
    check_plan_for(plan, problem.name, str(args.plan))
    violations = validate(problem, plan)
    if not violations:
        print(escaped(f"valid: {len(plan.actions)} actions reach the goal of {problem.name}"))
        if args.physics:
            from tamp_core.pipeline import BUILTIN, load_pipeline
            from tamp_core.plugins import load_registry

            name = args.pipeline or (
                plan.pipeline if plan.pipeline in BUILTIN else "opt-iis-sapien"
            )
            spec, _ = load_pipeline(name)
            if not execute_in_physics(problem, plan, spec.motion, load_registry(), name):
                return EXIT_NO_PLAN
        return EXIT_OK
    print(f"invalid: {len(violations)} violation(s)")
    for v in violations:
        print(f"  {escaped(v)}")
    return EXIT_NO_PLAN


def cmd_show(args: argparse.Namespace) -> int:
    from tamp_core.model import load_problem
    from tamp_core.plan import check_plan_for, load_plan
    from tamp_core.viz import IMAGE_SUFFIXES, draw_problem, draw_storyboard, undrawable

    if args.output is None and args.html is None:
        raise InputError("tamp show", "-o", "give -o PICTURE, --html FILE, or both")
    if args.three_d and args.output is None:
        raise InputError("tamp show", "--3d", "needs -o PICTURE (the 3D picture)")
    problem = load_problem(args.problem)
    plan = None if args.plan is None else load_plan(args.plan)
    if plan is not None:
        check_plan_for(plan, problem.name, str(args.plan))
        if plan.status != "solved" and not args.three_d:
            raise InputError(
                str(args.plan), "status", f"the plan is {plan.status!r}: nothing to draw"
            )
        why = undrawable(problem, plan, storyboard=args.output is not None)
        if why is not None:
            raise InputError(str(args.plan), *why)
    if args.html is not None:
        output_file(args.html, "tamp show", "--html", (".html", ".htm"))
    if args.output is None:
        return show_html(problem, plan, args)
    suffixes = (".png", ".jpg", ".jpeg") if args.three_d else IMAGE_SUFFIXES
    output_file(args.output, "tamp show", "-o", suffixes)
    if args.html is not None and show_html(problem, plan, args) != EXIT_OK:
        return EXIT_BAD_INPUT
    if args.three_d:
        from tamp_core.pipeline import load_pipeline
        from tamp_core.plugins import load_registry

        motion = load_pipeline("opt-iis-sapien")[0].motion
        ok = render_3d(problem, plan, motion, load_registry(), args.output, False)
        return EXIT_OK if ok else EXIT_BAD_INPUT
    if plan is None:
        draw_problem(problem, args.output)
    else:
        draw_storyboard(problem, plan, args.output)
    print(escaped(f"wrote {args.output}"))
    return EXIT_OK


def show_html(problem, plan, args: argparse.Namespace) -> int:
    """``tamp show --html``: the arm drawn by the pipeline ``--pipeline`` names (else the
    plan's, if built-in, else ``opt-iis-sapien``), which a plan file does not record."""
    from tamp_core.pipeline import BUILTIN, load_pipeline
    from tamp_core.plugins import load_registry

    default = plan.pipeline if plan is not None and plan.pipeline in BUILTIN else "opt-iis-sapien"
    name = args.pipeline or default
    registry = load_registry()
    motion = load_pipeline(name, registry)[0].motion
    ok = write_html(problem, plan, args.html, motion, registry, name, str(args.plan))
    return EXIT_OK if ok else EXIT_BAD_INPUT


def _forget_the_current_folder() -> None:
    """``python -m tamp_core.cli`` puts the current folder first on ``sys.path``, and plugin
    discovery (``importlib.metadata``) would then load any ``*.dist-info`` or ``*.egg-info``
    plugin lying there, as if it were installed. Take it off before anything discovers
    plugins: ``tamp`` loads what is installed, wherever it runs (tamp_core itself is imported
    by then)."""
    if sys.flags.safe_path or not sys.path:
        return
    first = sys.path[0]
    try:
        here = os.path.samefile(first or os.curdir, os.curdir)
    except OSError:
        return
    if here:
        del sys.path[0]


if __name__ == "__main__":
    _forget_the_current_folder()
    sys.exit(main())
