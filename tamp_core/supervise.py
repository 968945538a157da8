"""Deadlines that a component cannot ignore: the work runs in a forked child process, and the
parent ends the child at the deadline plus a grace period.

Why a process: Python cannot stop a thread, and a component stuck in C code (a solver's
``optimize()``, a deadlocked pipe, a ``sleep``) never looks at its deadline. Why fork rather
than spawn: the child starts with everything the parent has already loaded (the problem, the
registry, the imported plugins), so supervising costs milliseconds, not an interpreter start,
and the work may close over anything; only the messages to the parent are pickled.

The child dies with its parent (Linux's parent-death signal), so a parent ended by SIGTERM or
SIGKILL leaves no solve behind. Where ``fork`` does not exist the work runs in the process, and
its deadline is as advisory as the component makes it.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import pickle
import signal
import sys
import time
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Generic, TypeVar, cast

T = TypeVar("T")
Send = Callable[[object], None]

GRACE_S = 3.0
"""How long past its deadline the work may run before it is stopped: enough for a component
that does look at the deadline to return and for the plan to be validated, so that a cooperative
timeout keeps its own statistics and message."""
PR_SET_PDEATHSIG = 1
RACE_POLL_S = 0.01
"""How often :func:`first_final` looks for an answer: a race lasts seconds."""


SCHEDULING_HAZARD = (
    "this process runs at first-in-first-out real-time priority (SCHED_FIFO, `chrt -f`), "
    "where a thread that computes keeps its core from every thread of the same priority: a "
    "solver's own timer, the supervising parent and the bench's runner then cannot run, and "
    "no deadline holds; for a benchmark pinned to a core use round-robin (`chrt -r`)"
)


def scheduling_hazard() -> str | None:
    """:data:`SCHEDULING_HAZARD` when this process runs under ``SCHED_FIFO``, else None.

    Found on a benchmark pinned to one core at ``chrt -f``: the SMT planner's z3 check, in its
    worker thread, never yielded the core, and the run went minutes past its timeout
    (design notes, "Deadlines by a supervising parent"). The kernel's scheduler is beyond any
    deadline of ours, so the commands that keep deadlines say so before they start."""
    policy_of = getattr(os, "sched_getscheduler", None)
    fifo = getattr(os, "SCHED_FIFO", None)
    if policy_of is None or fifo is None:
        return None
    try:
        return SCHEDULING_HAZARD if policy_of(0) == fifo else None
    except OSError:
        return None


class Overran(Exception):
    """The work did not end by its deadline plus the grace period, and was killed."""


class Died(Exception):
    """The child process ended without an answer (a crash in C code, an out-of-memory kill)."""


def supervised(
    work: Callable[[Send], T],
    deadline: float,
    on_note: Send,
    grace_s: float = GRACE_S,
) -> T:
    """``work(send)`` in a forked child, its result returned (or its exception re-raised) here;
    :class:`Overran` once ``deadline + grace_s`` (a :func:`time.monotonic` time) passes, and
    :class:`Died` if the child ends without an answer.

    ``send(note)`` in the child calls ``on_note(note)`` here (the note is pickled). A Ctrl-C in
    the parent (or any exception there) kills the child too."""
    if not hasattr(os, "fork"):
        return work(on_note)
    pid, conn = _fork(work)
    with conn:
        try:
            return cast(T, _await(conn, pid, deadline + grace_s, on_note))  # work's result
        finally:
            _reap(pid)


class Forked(Generic[T]):
    """``work()`` started in a forked child that dies with this process, for a parent that
    goes on working meanwhile: it asks :meth:`ready` when it can (a descriptor to poll, so
    a solver's callback may ask between nodes) and takes :meth:`answer`, or :meth:`stop` s
    the child when it no longer needs one. Where ``fork`` does not exist, nothing starts
    and no answer comes."""

    def __init__(self, work: Callable[[], T]) -> None:
        self._conn: Connection | None = None
        self._pid = 0
        if not hasattr(os, "fork"):
            return
        self._pid, self._conn = _fork(lambda _send: work())

    def ready(self) -> bool:
        """Whether the child has answered or ended (then :meth:`answer` does not block)."""
        return self._conn is not None and self._conn.poll(0)

    def answer(self) -> T | None:
        """The work's result; None if it raised, or the child ended without one. Waits for
        the child if it has not answered yet."""
        if self._conn is None:
            return None
        try:
            kind, payload = self._conn.recv()
        except (EOFError, OSError):
            return None
        finally:
            self.stop()
        return cast(T, payload) if kind == "done" else None

    def stop(self) -> None:
        """End the child, answered or not, and collect it (no zombie is left behind)."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None
            _reap(self._pid)


def first_final(
    works: Sequence[Callable[[], T]],
    final: Callable[[T], bool],
    kill_at: float,
) -> list[T | None]:
    """Every work at once, each in a forked child of its own (:class:`Forked`), for a race:
    their answers, in the works' order, once one answer is ``final`` (the children still
    running are stopped, and answer None) or every child has answered. A child still running
    at ``kill_at`` (a :func:`time.monotonic` time) is stopped and answers None; so is one
    that raised or died. The parent only waits (it polls every :data:`RACE_POLL_S`), so the
    children have the cores."""
    racers = [Forked(work) for work in works]
    answers: list[T | None] = [None] * len(racers)
    running = set(range(len(racers)))
    try:
        while running and time.monotonic() < kill_at:
            done = [i for i in sorted(running) if racers[i].ready()]
            for i in done:
                running.discard(i)
                answers[i] = racers[i].answer()
                if answers[i] is not None and final(cast(T, answers[i])):
                    return answers
            if not done:
                time.sleep(RACE_POLL_S)
    finally:
        for racer in racers:
            racer.stop()
    return answers


def _fork(work: Callable[[Send], T]) -> tuple[int, Connection]:
    """``work(send)`` started in a forked child that dies with this process: the child's pid,
    and the end of the pipe its notes and its answer arrive on (:func:`_child`)."""
    read_fd, write_fd = os.pipe()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()  # else the child would print the parent's buffered output again
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child; its effects are what the tests see
        os.close(read_fd)
        _die_with_parent(parent)
        _child(work, Connection(write_fd, readable=False))
    os.close(write_fd)
    return pid, Connection(read_fd, writable=False)


def _child(work: Callable[[Send], T], conn: Connection) -> None:
    """Run the work and report; never return into the parent's code (``os._exit``)."""
    _forget_thread_pools()
    code = 0
    try:
        try:
            conn.send(("done", work(lambda note: conn.send(("note", note)))))
        except BaseException as err:  # noqa: BLE001 - every outcome goes to the parent
            code = 1
            conn.send(("raised", _portable(err)))
        conn.close()
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
    except BaseException:  # noqa: BLE001 - the parent is gone or the pipe broke
        code = 1
    os._exit(code)


def _await(conn: Connection, pid: int, kill_at: float, on_note: Send) -> object:
    while True:
        remaining = kill_at - time.monotonic()
        if remaining <= 0 or not conn.poll(remaining):
            if kill_at - time.monotonic() > 0:
                continue  # poll woke early
            os.kill(pid, signal.SIGKILL)
            raise Overran
        try:
            kind, payload = conn.recv()
        except EOFError:
            raise Died(_exit_reason(pid)) from None
        if kind == "note":
            on_note(payload)
        elif kind == "done":
            return payload
        else:
            raise payload


def _portable(err: BaseException) -> BaseException:
    """``err`` if it survives pickling, else a RuntimeError that keeps its type and text."""
    try:
        pickle.loads(pickle.dumps(err))
        return err
    except Exception:  # noqa: BLE001 - any exception may refuse pickling
        return RuntimeError(f"{type(err).__name__}: {err}")


def _forget_thread_pools() -> None:
    """Thread pools that a library started in the parent are gone in the child (``fork`` copies
    only the calling thread), but the library does not know: HiGHS, once it has solved in the
    parent (a library user's earlier solve, a test), would wait in the child for its workers
    for ever, at full CPU. Its global scheduler is dropped without waiting, and the next solve
    starts a new one."""
    highspy = sys.modules.get("highspy")
    if highspy is not None:
        highspy.Highs.resetGlobalScheduler(False)


def _die_with_parent(parent: int) -> None:
    """Ask Linux to SIGKILL this process when its parent dies (a no-op elsewhere); if the
    parent died before the request, end now."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:
        os._exit(1)


def _reap(pid: int) -> None:
    """Kill the child if it still runs (an exception here, a Ctrl-C) and collect it."""
    try:
        done, _status = os.waitpid(pid, os.WNOHANG)
        if done == 0:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    except ChildProcessError:
        pass


def _exit_reason(pid: int) -> str:
    try:
        _done, status = os.waitpid(pid, 0)
    except ChildProcessError:
        return "the child process ended without an answer"
    if os.WIFSIGNALED(status):
        name = signal.Signals(os.WTERMSIG(status)).name
        return f"the child process was ended by {name} without an answer"
    return f"the child process exited with code {os.WEXITSTATUS(status)} without an answer"
