"""Fuzzing every input file through the real ``tamp`` command (issue 11, docs/reliability.md).

Valid files (an OP-3 and a Tower problem, their plans, a pipeline) are mutated at random, both
knowing their structure (a field deleted, replaced by any JSON value, a list item doubled, a
name changed to a symbol of the domain, a number to an extreme) and byte by byte (a byte
flipped, a span cut, a token such as an alias bomb, a Latin-1 byte or 5000 digits put in), then
run through :func:`tamp_core.cli.main` in this process: ``validate`` and ``show`` for a
mutated problem or plan, ``solve`` (2 s timeout) for a mutated problem or pipeline.

The property, for every case: exit 0 or 1 with a status on stdout, or exit 2 with one line on
stderr of at most 300 characters naming the file (and, in it, the field or the line); never an
exception out of ``main`` (a traceback), never more than 10 s (of CPU: the machine is shared;
a case that waits is caught by a 30 s alarm), never more than 1 GB (the address space is
limited to 1 GB more than before the case, so an allocation beyond fails).

CI runs a short, derandomized run (:data:`CI_CASES` per test). The long run sets
``TAMP_FUZZ_CASES`` (cases per test), ``TAMP_FUZZ_REPORT`` (a JSON file for the figures) and
``TAMP_FUZZ_LOG`` (a JSON line per case: command, exit code, seconds, first output line);
docs/reliability.md gives its command and figures.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import os
import resource
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import assume as hypothesis_assume
from hypothesis import strategies as st

from tamp_core.cli import main
from tamp_core.errors import escaped
from tests.test_files_writes import unwritable

CI_CASES = 25
CASES = int(os.environ.get("TAMP_FUZZ_CASES", "0")) or CI_CASES
LONG = CASES != CI_CASES
LOG = os.environ.get("TAMP_FUZZ_LOG")
MAX_S = 10.0
MAX_EXTRA_BYTES = 1 << 30
MAX_LINE = 300
SOLVE_TIMEOUT = "2"

FUZZ = settings(
    max_examples=CASES,
    deadline=None,
    derandomize=not LONG,
    database=None if not LONG else settings.default.database,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

SYMBOLS = ["goal", "start", "buffer", "item", "location", "at", "on", "holding", "handempty"]
SYMBOLS += ["pick", "place", "stack", "unstack", "clear", "built", "has-goal", "obj-b1", "and"]
STRINGS = ["", " ", "a", "A", "b1", "t2", "é", "a\nb", "\x00", "\ud800", "x" * 5000, "-", "1"]
ESCAPES = ["\x1b[2J", "palm\x1b]0;title\x07", "\u202e1b", "a\rvalid: 3 actions", "\x9b31m"]
"""Names that would act on a terminal (issue 24, 8): every stream must show them escaped."""
STRINGS += ESCAPES + ["x" * 101]
NUMBERS = [0, -1, 1, 3, 0.0, -0.0, 0.5, -0.5, 1e-7, 1e-300, 1e300, 2**63, -(2**63), 3.0]
NUMBERS += [float("nan"), float("inf"), float("-inf"), True, False, 10**20, 0.7853981633974483]
NUMBERS += [1e16, -1e16, 1e6 + 1, 1e-5, 1e3 + 1]  # huge angles; the bounds of lengths
WHOLE_TURNS = [1, 1000, 10**5, 10**7, 10**15]
"""How many whole turns the ``turn`` change adds to a number: up to 1e5 an angle stays within
``MAX_ANGLE_RAD`` (and the same quarter turn), beyond it is bad input (issue 24, 4)."""
SCALES = [1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 10.0, 1e3, 1e4, 1e308]
"""Factors on every length of a problem and its plan (issue 24, 9): from 1e-3 to 1e3 the OP and
Tower problems still load; at 1e-5 and below, and 1e4 and above, some length is out of bounds."""
LOADS_SCALED = {1e-3, 1e-2, 10.0, 1e3}
KEYS = ["name", "shape", "start", "on", "size", "type", "pose", "stack", "object", "options"]
KEYS += ["timeout_s", "seed", "min_horizon", "max_horizon", "mode", "buffer_samples", "colour"]
COMPONENTS = ["smt", "sampling", "aabb-mip", "circle-miqcp", "opt", "planar", "iis", "block"]
COMPONENTS += ["none", "nosuch", "smp1", "smp2", "highs", "scip", "l1", "squared"]


def _bomb(levels: int = 9) -> bytes:
    lines = ["x0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, levels + 1):
        lines.append(f"x{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return ("\n".join(lines) + "\n").encode()


TOKENS = [b"\xe9", b"\xff\xfe", b"\x00", b"\t", b"\n", b"\r\n", b" ", b"[", b"]", b"{", b"}"]
TOKENS += [b":", b": ", b"- ", b"'", b'"', b",", b"&a ", b"*a", b"*a9", b"!!set ", b"!!binary "]
TOKENS += [b"!!python/object:os.system ", b"<<: ", b"~", b".inf", b".nan", b"-", b"1e999"]
TOKENS += [b"9" * 5000, b"[" * 2000, b"NaN", b"Infinity", b'"\\ud800"', b"---\n", b"? "]
TOKENS += [b"goal", b"start", b"true", b"yes", b"0x1F", b"0o17", b"1_000", b"2024-01-01"]


# --------------------------------------------------------------------- the run of one case


@dataclass
class Figures:
    """What the long run reports: cases, exit codes, slowest case, peak memory."""

    cases: int = 0
    codes: dict[str, int] = field(default_factory=dict)
    slowest_s: float = 0.0
    slowest: str = ""
    started: float = field(default_factory=time.monotonic)


FIGURES = Figures()


class Hang(Exception):
    """A case ran past twice its time budget (the alarm fired)."""


@contextlib.contextmanager
def limits():
    """At most 1 GB more address space than now, and an alarm at 3 x MAX_S."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (_address_space() + MAX_EXTRA_BYTES, hard))

    def alarm(_signum, _frame):
        raise Hang(f"still running after {3 * MAX_S} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, 3 * MAX_S)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _cpu_s() -> float:
    """CPU seconds of this process (and its threads): what a case costs, whatever else runs
    on the machine (the wall clock is for the alarm, which catches a case that waits)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _address_space() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmSize in /proc/self/status")


def in_process(call) -> tuple[int, str, str, float]:
    """``call()`` (a ``tamp`` command run in-process) under the fuzz limits, with its output
    captured: its exit code, stdout, stderr and CPU seconds; counted in :data:`FIGURES`."""
    out, err = io.StringIO(), io.StringIO()
    started = _cpu_s()
    with limits(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = call()
    elapsed = _cpu_s() - started
    FIGURES.cases += 1
    FIGURES.codes[str(code)] = FIGURES.codes.get(str(code), 0) + 1
    return code, out.getvalue(), err.getvalue(), elapsed


def run_case(argv: list[str], *files: Path | str) -> int:
    """Run ``tamp ARGV`` in-process and assert the property; an error must name one of
    ``files``, the inputs the command reads (the mutated one, or the other when the mutation
    makes them disagree, e.g. a plan for another problem). Returns the exit code."""

    def call() -> int:
        try:
            return main(argv)
        except SystemExit as exit_:  # argparse: the argv is fixed, so never expected
            return exit_.code

    code, stdout, stderr, elapsed = in_process(call)
    if LOG:
        with open(LOG, "a") as log:
            first = (stderr or stdout).splitlines()[:1] or [""]
            log.write(json.dumps([argv[0], code, round(elapsed, 2), first[0][:200]]) + "\n")
    if elapsed > FIGURES.slowest_s:
        FIGURES.slowest_s, FIGURES.slowest = elapsed, " ".join(argv[:1])
    shown = f"tamp {' '.join(argv)}\nexit {code}\nstdout: {stdout[:800]}\nstderr: {stderr[:800]}"
    assert elapsed <= MAX_S, f"took {elapsed:.1f} s\n{shown}"
    assert code in (0, 1, 2), shown
    raw = [c for c in stdout + stderr if c != "\n" and not c.isprintable()]
    assert not raw, f"unescaped {raw[:5]}\n{shown}"
    if code == 2:
        lines = stderr.splitlines()
        assert len(lines) == 1, shown
        heads = [f"tamp: error: {escaped(f)}: " for f in files]
        head = next((h for h in heads if lines[0].startswith(h)), None)
        assert head is not None, shown
        assert len(lines[0]) <= MAX_LINE, shown
        assert lines[0][len(head) :].strip(), shown
    else:
        assert stderr == "" or stderr.startswith("no 3D rendering"), shown
        assert stdout.strip(), shown
    return code


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    path = os.environ.get("TAMP_FUZZ_REPORT")
    if path:
        peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        figures = {
            "cases": FIGURES.cases,
            "exit_codes": FIGURES.codes,
            "slowest_case_s": round(FIGURES.slowest_s, 2),
            "slowest_command": FIGURES.slowest,
            "wall_s": round(time.monotonic() - FIGURES.started, 1),
            "peak_rss_mb": round(peak_kb / 1024),
        }
        Path(path).write_text(json.dumps(figures, indent=2) + "\n")


# --------------------------------------------------------------------- the valid files


@dataclass(frozen=True)
class Corpus:
    folder: Path
    problems: dict[str, Any]
    plans: dict[str, Any]
    pipeline: dict[str, Any]


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> Corpus:
    """OP-3 seed 0 solved by smp2 and Tower seed 3 by opt-iis, and an smp2 pipeline file."""
    folder = tmp_path_factory.mktemp("fuzz")
    problems, plans = {}, {}
    for name, family, size, pipeline in (
        ("op", "op", "3", "smp2"),
        ("tower", "tower", None, "opt-iis"),
    ):
        path = folder / f"{name}.yaml"
        sized = ["--size", size] if size else []
        assert main(["generate", family, *sized, "--seed", "3", "-o", str(path)]) == 0
        out = folder / f"{name}-solved"
        assert main(["solve", str(path), "--pipeline", pipeline, "--out", str(out)]) == 0
        problems[name] = yaml.safe_load(path.read_text())
        plans[name] = json.loads((out / "plan.json").read_text())
    pipeline = {
        "task_planner": {"name": "smt", "options": {"max_horizon": 12}},
        "grounder": {"name": "sampling", "options": {"mode": "smp2"}},
        "feedback": "block",
        "motion": {"name": "planar"},
        "timeout_s": 30,
        "seed": 0,
    }
    return Corpus(folder, problems, plans, pipeline)


# --------------------------------------------------------------------- mutations

LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.sampled_from(SYMBOLS + STRINGS + COMPONENTS),
    st.sampled_from(NUMBERS),
)
VALUES = st.recursive(
    LEAVES,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)


def _containers(doc: Any, path: tuple = ()) -> list[tuple]:
    """Every path to a value in ``doc`` (keys and indices)."""
    found = [path]
    if isinstance(doc, dict):
        for k, v in doc.items():
            found += _containers(v, (*path, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            found += _containers(v, (*path, i))
    return found


def _get(doc: Any, path: tuple) -> Any:
    for p in path:
        doc = doc[p]
    return doc


OPS = ["delete", "replace", "double", "add-key", "number", "string", "wrap"]
OPS += ["nudge", "nudge", "nudge", "swap", "swap", "reuse", "reuse", "turn"]
"""Half of the changes keep the types right and break the meaning (a pose moved a little, two
actions swapped, one object's name given to another), so the semantic checks and the validator
see as many cases as the schema does."""
NUDGES = [1e-7, 1e-6, 1e-5, 1e-3, 0.01, 0.05, 0.2, 1.5707963267948966, 3.141592653589793]


def _strings(doc: Any) -> list[str]:
    if isinstance(doc, str):
        return [doc]
    if isinstance(doc, dict):
        return [s for v in doc.values() for s in _strings(v)]
    if isinstance(doc, list):
        return [s for v in doc for s in _strings(v)]
    return []


def mutate(data: st.DataObject, doc: Any) -> Any:
    """One to four structural changes (mostly one: a case with several is mostly refused by
    the schema at the first), at random places (half the time at a leaf: a number or a
    string)."""
    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.sampled_from([1, 1, 1, 2, 3, 4]), label="changes")):
        paths = _containers(doc)
        leaves = [p for p in paths if not isinstance(_get(doc, p), dict | list)]
        pool = leaves if leaves and data.draw(st.booleans(), label="a leaf?") else paths
        path = data.draw(st.sampled_from(pool), label="path")
        op = data.draw(st.sampled_from(OPS), label="op")
        if not path:
            if op == "replace":
                doc = data.draw(VALUES, label="document")
            continue
        parent, key = _get(doc, path[:-1]), path[-1]
        value = parent[key]
        if op == "delete":
            del parent[key]
        elif op == "replace":
            parent[key] = data.draw(VALUES, label="value")
        elif op == "double" and isinstance(value, list) and value:
            value.append(copy.deepcopy(data.draw(st.sampled_from(value), label="item")))
        elif op == "add-key" and isinstance(value, dict):
            key_name = data.draw(st.sampled_from(KEYS) | st.text(max_size=6), label="key")
            value[key_name] = data.draw(VALUES, label="value")
        elif op == "number" and isinstance(value, int | float):
            parent[key] = data.draw(st.sampled_from(NUMBERS), label="number")
        elif op == "string" and isinstance(value, str):
            parent[key] = data.draw(st.sampled_from(SYMBOLS + STRINGS + COMPONENTS), label="str")
        elif op == "wrap":
            parent[key] = [value]
        elif op == "nudge" and isinstance(value, int | float) and not isinstance(value, bool):
            delta = data.draw(st.sampled_from(NUDGES), label="delta")
            parent[key] = value + delta * data.draw(st.sampled_from([-1, 1]), label="sign")
        elif op == "turn" and isinstance(value, int | float) and not isinstance(value, bool):
            whole = data.draw(st.sampled_from(WHOLE_TURNS), label="whole turns")
            parent[key] = value + whole * 2 * 3.141592653589793
        elif op == "swap" and isinstance(value, list) and len(value) >= 2:
            i, j = (data.draw(st.integers(0, len(value) - 1), label="index") for _ in "ij")
            value[i], value[j] = value[j], value[i]
        elif op == "reuse" and isinstance(value, str):
            parent[key] = data.draw(st.sampled_from(_strings(doc)), label="other string")
    return doc


POSES = {"start", "pose", "base", "hand_pose", "object_pose"}
"""Keys of ``[x, y, theta]`` lists: ``scale_lengths`` scales x and y."""
LENGTHS = {"center", "size", "radius", "height", "grasp_depth", "bottom", "ee_displacement_m"}
"""Keys of lengths or lists of them (``size`` only as a list: the top-level one is OP-X's X)."""


def scale_lengths(doc: Any, factor: float) -> Any:
    """``doc`` (a problem or a plan) with every length times ``factor``, angles kept: the same
    problem, or the same plan, at another scale."""
    if isinstance(doc, list):
        return [scale_lengths(v, factor) for v in doc]
    if not isinstance(doc, dict):
        return doc
    out = {}
    for key, value in doc.items():
        if key in POSES and isinstance(value, list) and len(value) == 3:
            out[key] = [value[0] * factor, value[1] * factor, value[2]]
        elif key in LENGTHS and isinstance(value, list):
            out[key] = [v * factor for v in value]
        elif key in LENGTHS and isinstance(value, int | float) and key != "size":
            out[key] = value * factor
        else:
            out[key] = scale_lengths(value, factor)
    return out


def serialize(data: st.DataObject, doc: Any, as_json: bool) -> bytes:
    if as_json or data.draw(st.booleans(), label="YAML as JSON"):
        return json.dumps(doc, indent=2).encode()  # one value a line, as tamp writes plans
    try:
        return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True).encode("utf-8", "replace")
    except (yaml.YAMLError, UnicodeEncodeError):
        return json.dumps(doc).encode()


def scramble(data: st.DataObject, text: bytes) -> bytes:
    """Up to four byte-level edits; sometimes an alias bomb's definitions put in front."""
    out = bytearray(text)
    if data.draw(st.integers(0, 9), label="bomb?") == 0:
        out[:0] = _bomb()
    for _ in range(data.draw(st.integers(0, 4), label="edits")):
        at = data.draw(st.integers(0, len(out)), label="at")
        op = data.draw(st.sampled_from(["flip", "cut", "insert", "copy", "truncate"]), label="edit")
        if op == "flip" and at < len(out):
            out[at] ^= data.draw(st.integers(1, 255), label="bits")
        elif op == "cut":
            del out[at : at + data.draw(st.integers(1, 40), label="span")]
        elif op == "insert":
            out[at:at] = data.draw(st.sampled_from(TOKENS), label="token")
        elif op == "copy":
            span = bytes(out[at : at + data.draw(st.integers(1, 200), label="span")])
            out[at:at] = span * data.draw(st.integers(1, 3), label="times")
        elif op == "truncate":
            del out[at:]
    return bytes(out)


def mutated_file(data: st.DataObject, doc: Any, path: Path, as_json: bool) -> Path:
    how = data.draw(st.sampled_from(["structure", "structure", "bytes", "both"]), label="how")
    if how != "bytes":
        doc = mutate(data, doc)
    text = serialize(data, doc, as_json)
    if how != "structure":
        text = scramble(data, text)
    path.write_bytes(text)
    return path


# --------------------------------------------------------------------- the properties


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_fuzzed_problem(corpus: Corpus, data: st.DataObject, tmp_path_factory) -> None:
    """A mutated problem through ``tamp validate`` with its (now maybe wrong) plan, and through
    ``tamp solve`` (smp2, 2 s) or ``tamp show`` when it still loads."""
    which = data.draw(st.sampled_from(sorted(corpus.problems)), label="problem")
    folder = tmp_path_factory.mktemp("case")
    problem = mutated_file(data, corpus.problems[which], folder / "problem.yaml", as_json=False)
    plan = folder / "plan.json"
    plan.write_text(json.dumps(corpus.plans[which]))
    run_case(["validate", str(problem), str(plan)], problem, plan)
    then = data.draw(st.sampled_from(["none", "solve", "show"]), label="then")
    if then == "solve":
        argv = ["solve", str(problem), "--timeout", SOLVE_TIMEOUT, "--out", str(folder / "o")]
        run_case(argv, problem, "smp2")
    elif then == "show":
        run_case(["show", str(problem), "-o", str(folder / "p.png")], problem)


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_fuzzed_plan(corpus: Corpus, data: st.DataObject, tmp_path_factory) -> None:
    """A mutated plan through ``tamp validate``, sometimes ``tamp show`` too."""
    which = data.draw(st.sampled_from(sorted(corpus.plans)), label="plan")
    folder = tmp_path_factory.mktemp("case")
    problem = folder / "problem.yaml"
    problem.write_text(yaml.safe_dump(corpus.problems[which], sort_keys=False))
    plan = mutated_file(data, corpus.plans[which], folder / "plan.json", as_json=True)
    run_case(["validate", str(problem), str(plan)], plan)
    if data.draw(st.booleans(), label="show"):
        run_case(["show", str(problem), str(plan), "-o", str(folder / "s.png")], plan)


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_fuzzed_pipeline(corpus: Corpus, data: st.DataObject, tmp_path_factory) -> None:
    """A mutated pipeline through ``tamp solve`` on OP-3 (2 s timeout)."""
    folder = tmp_path_factory.mktemp("case")
    problem = folder / "problem.yaml"
    problem.write_text(yaml.safe_dump(corpus.problems["op"], sort_keys=False))
    pipeline = mutated_file(data, corpus.pipeline, folder / "pipeline.yaml", as_json=False)
    argv = ["solve", str(problem), "--pipeline", str(pipeline), "--timeout", SOLVE_TIMEOUT]
    run_case([*argv, "--out", str(folder / "o")], pipeline)


# --------------------------------------------------------------------- corrupted records
# Issue 24: ``tamp bench --resume`` reads ``runs.jsonl`` back. A mutated record line (the
# mutations above, on one record) or a scrambled file (bytes cut, flipped, a token put in, the
# file truncated as a kill would) goes through ``tamp bench --resume`` on a folder whose
# records cover the benchmark, so that usually nothing runs (a mutation that moves a record's
# key makes its run real: OP-3, smp2, 5 s at most).

RECORD = {"suite": "op-3", "method": "smp2", "problem": "op3-seed0", "status": "solved"}
RECORD |= {"message": "", "setup_s": 1.5, "total_s": 0.4, "validation_s": 0.01}
RECORD |= {"task_planning_s": 0.1, "grounding_s": 0.2, "iis_s": 0.0, "motion_planning_s": 0.1}
RECORD |= {"skeletons": 1, "constraints_added": 0, "horizon": 6, "makespan": 6}
RECORD |= {"ee_displacement_m": 1.25, "objective": None, "makespan_lower_bound": None}
RECORD |= {"timeout_s": 5.0, "wall_s": 3.0, "host": "node"}


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_fuzzed_records(data: st.DataObject, tmp_path_factory) -> None:
    """Exit 0 with the table on stdout, or exit 2 with one line naming ``runs.jsonl`` (and in
    it the line) or the flag a record disagrees with (``--timeout``)."""
    out = tmp_path_factory.mktemp("case") / "bench"
    out.mkdir()
    lines = [{**RECORD, "trial": t} for t in range(3)]
    which = data.draw(st.integers(0, 2), label="record")
    how = data.draw(st.sampled_from(["structure", "structure", "bytes", "both"]), label="how")
    docs: list = list(lines)
    if how != "bytes":
        docs[which] = mutate(data, lines[which])
    text = b"".join(json.dumps(d).encode() + b"\n" for d in docs)
    if how != "structure":
        text = scramble(data, text)
    runs = out / "runs.jsonl"
    runs.write_bytes(text)
    argv = ["bench", "--suite", "op-3", "--methods", "smp2", "--trials", "3", "--timeout", "5"]
    argv += ["--jobs", "1", "--resume", "--out", str(out)]
    code, stdout, stderr, elapsed = in_process(lambda: main(argv))
    shown = f"{text[:600]!r}\nexit {code}\nstdout: {stdout[:400]}\nstderr: {stderr[:800]}"
    assert elapsed <= MAX_S, f"took {elapsed:.1f} s\n{shown}"
    assert code in (0, 2), shown
    err = stderr.splitlines()
    if code == 2:
        assert len(err) == 1 and len(err[0]) <= MAX_LINE, shown
        heads = (f"tamp: error: {runs}:", "tamp: error: tamp bench: --timeout: ")
        assert err[0].startswith(heads), shown
    else:
        assert len(err) == 1 and " runs to do " in err[0], shown
        assert stdout.startswith("| Problem |"), shown


# --------------------------------------------------------------------- outputs
# Issue 24: every output path as an attacker or a careless user would set it, for each
# command that writes: a symlink (to a file, a folder, nowhere), a folder, a pipe, a path under
# a file, a folder that cannot be written in, or an ordinary new or existing file. Whatever it
# is, nothing outside the output folder changes and no temporary file is left.

OUTPUT_KINDS = ["new", "file", "link-to-file", "dangling-link", "link-to-folder", "folder"]
OUTPUT_KINDS += ["under-a-file", "pipe", "unwritable"]
WRITERS = {
    "generate": ("-o", "p.yaml", False),
    "show": ("-o", "p.png", False),
    "solve": ("--out", "plan.json", False),  # the kind is given to DIR/plan.json
    "solve-out": ("--out", "o", True),  # ... or to DIR itself
    "export": ("--export-programs", "programs", True),
}


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_fuzzed_output(corpus: Corpus, data: st.DataObject, tmp_path_factory) -> None:
    """Exit 2 with one line naming the command and its flag when the output must not be
    written (a symlink, a pipe, the wrong kind, no way to write), before any work (nothing on
    stdout); otherwise the command runs and writes a regular file. Either way a symlink's
    target is untouched, a dangling one still points nowhere, and no ``.*.tmp`` is left."""
    command = data.draw(st.sampled_from(sorted(WRITERS)), label="command")
    kind = data.draw(st.sampled_from(OUTPUT_KINDS), label="kind")
    flag, name, is_folder = WRITERS[command]
    case = tmp_path_factory.mktemp("case")
    elsewhere = case / "elsewhere"
    elsewhere.mkdir()
    precious, nowhere = elsewhere / "precious.txt", elsewhere / "nowhere"
    precious.write_text("precious\n")
    problem = case / "problem.yaml"
    problem.write_text(yaml.safe_dump(corpus.problems["op"], sort_keys=False))
    parent = case / "out"
    if kind == "unwritable":
        found = unwritable(case / "read-only")
        hypothesis_assume(found is not None)
        parent = found
    elif kind == "under-a-file":
        parent.write_text("a file\n")
    else:
        parent.mkdir()
    target = parent / name
    if kind == "file":
        target.write_text("old\n")
    elif kind == "link-to-file":
        target.symlink_to(precious)
    elif kind == "dangling-link":
        target.symlink_to(nowhere)
    elif kind == "link-to-folder":
        target.symlink_to(elsewhere)
    elif kind == "folder":
        target.mkdir()
    elif kind == "pipe":
        os.mkfifo(target)
    argv = {
        "generate": ["generate", "op", "--size", "3", "--seed", "1", "-o", str(target)],
        "show": ["show", str(problem), "-o", str(target)],
        "solve": ["solve", str(problem), "--out", str(parent)],
        "solve-out": ["solve", str(problem), "--out", str(target)],
        "export": ["solve", str(problem), "--pipeline", "opt", "--out", str(case / "o")]
        + ["--export-programs", str(target)],
    }[command]
    if command in ("solve", "solve-out", "export"):
        argv += ["--timeout", SOLVE_TIMEOUT]
    code, out, stderr, elapsed = in_process(lambda: main(argv))
    err = stderr.splitlines()
    shown = f"{kind}: tamp {' '.join(argv)}\nexit {code}\nstdout: {out[:400]}\nstderr: {err}"
    assert elapsed <= MAX_S, f"took {elapsed:.1f} s\n{shown}"
    assert "".join(out.splitlines() + err).isprintable(), shown
    writable = kind == "new" or kind == ("folder" if is_folder else "file")
    if writable:
        assert code in (0, 1) and out.strip(), shown
        written = target / "index.csv" if command == "export" else target
        if command == "solve-out":
            written = target / "plan.json"
        assert written.is_file() and not written.is_symlink(), shown
        assert written.read_bytes() != b"old\n", shown
    else:
        assert code == 2 and out == "", shown
        assert len(err) == 1 and len(err[0]) <= MAX_LINE, shown
        source = "tamp solve" if command in ("solve-out", "export") else f"tamp {command}"
        assert err[0].startswith(f"tamp: error: {source}: {flag}: "), shown
    assert precious.read_text() == "precious\n", shown
    assert sorted(p.name for p in elsewhere.iterdir()) == ["precious.txt"], shown
    if kind.endswith("link"):
        assert target.is_symlink(), shown
    assert not [p for p in case.rglob(".*.tmp")], shown


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_fuzzed_scale(corpus: Corpus, data: st.DataObject, tmp_path_factory) -> None:
    """A problem and its plan scaled together by a factor from 1e-7 to 1e308 (issue 24, 9),
    sometimes mutated too, through ``tamp validate`` and ``solve`` or ``show``. Unmutated, a
    factor within the bounds loads (exit 0 or 1) and one beyond them is exit 2."""
    which = data.draw(st.sampled_from(sorted(corpus.problems)), label="problem")
    factor = data.draw(st.sampled_from(SCALES), label="factor")
    folder = tmp_path_factory.mktemp("case")
    problem_doc = scale_lengths(corpus.problems[which], factor)
    plan_doc = scale_lengths(corpus.plans[which], factor)
    mutated = data.draw(st.booleans(), label="mutated")
    problem = folder / "problem.yaml"
    if mutated:
        mutated_file(data, problem_doc, problem, as_json=False)
    else:
        problem.write_text(yaml.safe_dump(problem_doc, sort_keys=False))
    plan = folder / "plan.json"
    plan.write_text(json.dumps(plan_doc))
    code = run_case(["validate", str(problem), str(plan)], problem, plan)
    if not mutated:
        assert (code != 2) == (factor in LOADS_SCALED), f"factor {factor}: exit {code}"
    then = data.draw(st.sampled_from(["none", "solve", "show"]), label="then")
    if then == "solve":
        argv = ["solve", str(problem), "--timeout", SOLVE_TIMEOUT, "--out", str(folder / "o")]
        run_case(argv, problem, "smp2")
    elif then == "show":
        run_case(["show", str(problem), "-o", str(folder / "p.png")], problem)
