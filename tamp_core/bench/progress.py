"""A progress bar with an ETA for ``tamp bench``, on stderr, only when stderr is a terminal.

A benchmark can run for hours, so a person watching wants to know how far it is and when it
will end; a log file or CI output wants none of it (``runs.jsonl`` is the log: ``tail -f`` it).
"""

from __future__ import annotations

import sys
from datetime import timedelta
from types import TracebackType

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
)
from rich.table import Column
from rich.text import Text


class MeanRateEta(ProgressColumn):
    """Remaining time at the mean rate since the start.

    Rich's own estimate needs several completions inside a sliding window; benchmark runs are
    few and long, so the whole-run mean is both available sooner and steadier."""

    def render(self, task: Task) -> Text:
        if not task.completed or task.elapsed is None or task.total is None:
            return Text("eta -:--:--", style="cyan")
        left = task.elapsed / task.completed * (task.total - task.completed)
        return Text(f"eta {timedelta(seconds=round(left))}", style="cyan")


class BenchProgress:
    """Counts finished runs; shows the last one and how many did not solve."""

    def __init__(self, total: int, enabled: bool | None = None) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.total = total
        self.unsolved = 0
        self._bar: Progress | None = None
        self._task: TaskID | None = None

    def __enter__(self) -> BenchProgress:
        if self.enabled and self.total:
            self._bar = Progress(
                TextColumn("[bold]bench"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("elapsed"),
                TimeElapsedColumn(),
                MeanRateEta(table_column=Column(no_wrap=True, min_width=14)),
                TextColumn(
                    "{task.description}", table_column=Column(no_wrap=True, overflow="ellipsis")
                ),
                console=Console(stderr=True),
            )
            self._bar.start()
            self._task = self._bar.add_task("", total=self.total)
        return self

    def advance(self, record: dict) -> None:
        """Count one finished run (the ``on_done`` of the executors)."""
        if record.get("status") != "solved":
            self.unsolved += 1
        if self._bar is None or self._task is None:
            return
        last = f"{record['suite']} {record['method']} #{record['trial']}: {record['status']}"
        self._bar.update(self._task, advance=1, description=f"{last} (unsolved {self.unsolved})")

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._bar is not None:
            self._bar.stop()
