"""Progress on long commands, drawn with ``rich`` on standard error.

Shown only when standard error is a terminal and ``--quiet`` was not given; standard output
(the summary, ``--json``) never carries it, so a piped or scripted command prints exactly what
it did without progress. Two kinds of line:

- a *run*: the task and phase being run, the simulated time against the limit and the
  real-time factor; it watches the run through its clock (`Progress.watch`), which it wraps
  without changing what the clock does, so the run ticks exactly as without progress. A new
  phase is drawn at the first look after it is entered, so which phases are shown does not
  depend on how fast the machine is — on any clock but a rig's real-time one (``realtime``:
  its loop is not made to wait for the terminal; a view's run paced to the wall is drawn,
  between its paced ticks);
- *trials*: trials done of the total, with the elapsed time and an ETA (`Progress.trials`).

``rich`` is imported only when progress is shown (start-up stays fast).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["Progress", "progress_for"]

CHECK_EVERY = 1024
"""Ticks between two looks at the wall clock (one ``perf_counter`` call per ≈ 1 ms of sim)."""
REDRAW_S = 0.1
"""Wall-clock seconds between two updates of a run's line."""


class Progress:
    """Progress lines on standard error, or nothing at all when ``enabled`` is false."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self._bar: Any = None

    def __enter__(self) -> Progress:
        if self.enabled:
            self._bar = _new_bar()
            self._bar.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    @contextmanager
    def trials(self, total: int, what: str = "trials") -> Iterator[_Advance]:
        """A line counting ``total`` trials; ``advance(detail)`` after each one."""
        if self._bar is None:
            yield _Advance(None, None)
            return
        task = self._bar.add_task(what, total=total, detail="")
        try:
            yield _Advance(self._bar, task)
        finally:
            self._bar.remove_task(task)

    @contextmanager
    def watch(self, run, label: str = "") -> Iterator[None]:
        """A line following ``run`` while it ticks (its clock is wrapped meanwhile)."""
        if self._bar is None:
            yield
            return
        task = self._bar.add_task(label or run.loaded.protocol.name, total=None, detail="")
        clock = run.setup.clock
        run.setup.clock = _WatchedClock(clock, _RunLine(run, self._bar, task, label))
        try:
            yield
        finally:
            run.setup.clock = clock
            self._bar.remove_task(task)


def progress_for(args) -> Progress:
    """The progress of a command parsed into ``args``: on unless ``--quiet`` or standard
    error is not a terminal."""
    return Progress(not getattr(args, "quiet", False) and sys.stderr.isatty())


class _Advance:
    """Moves a trials line on by one trial; a no-op without a display."""

    def __init__(self, bar, task):
        self._bar, self._task = bar, task

    def __call__(self, detail: str = "") -> None:
        if self._bar is not None:
            self._bar.update(self._task, advance=1, detail=detail)


class _RunLine:
    """Writes a run's task, phase, simulated time and real-time factor into its line."""

    def __init__(self, run, bar, task, label: str):
        self.supervisor, self.limit = run.supervisor, run.loop.max_time
        self.tasks = [f"{c.task.kind} {c.task.sphere}" for c in run.supervisor.run.tasks]
        self.bar, self.task, self.label = bar, task, label
        self.wall0 = self.drawn = time.perf_counter()
        self.sim0: float | None = None
        self.shown = ""
        self.at_once = not run.setup.clock.realtime

    def update(self, t: float) -> None:
        now = time.perf_counter()
        if self.sim0 is None:
            self.sim0 = t
        state = self.supervisor.state
        changed = state != self.shown
        if not changed and now - self.drawn < REDRAW_S:
            return
        self.drawn, self.shown = now, state
        head, _, phase = state.partition(".")
        where = state
        if head.startswith("task") and head[4:].isdigit():
            index = int(head[4:])
            what = self.tasks[index - 1] if 0 < index <= len(self.tasks) else head
            where = f"task {index}/{len(self.tasks)} {what} · {phase}"
        factor = (t - self.sim0) / (now - self.wall0)
        prefix = f"{self.label}: " if self.label else ""
        self.bar.update(self.task, description=f"{prefix}{where}",
                        detail=f"t = {t:.1f} s of {self.limit:g} s · {factor:.0f}× real time")
        if changed and self.at_once:
            self.bar.refresh()


class _WatchedClock:
    """A run's clock with a look at the progress every `CHECK_EVERY` ticks; time itself is
    the wrapped clock's."""

    def __init__(self, clock, line: _RunLine):
        self._clock, self._line = clock, line
        self.realtime = clock.realtime
        self._count = 0

    def now(self) -> float:
        return self._clock.now()

    def wait_until(self, t: float) -> None:
        self._count += 1
        if self._count >= CHECK_EVERY:
            self._count = 0
            self._line.update(t)
        self._clock.wait_until(t)


def _new_bar():
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    class _Counted(MofNCompleteColumn):
        """``done/total`` for a trials line, nothing for a run's."""

        def render(self, task):
            return super().render(task) if task.total is not None else ""

    class _Remaining(TimeRemainingColumn):
        def render(self, task):
            return super().render(task) if task.total is not None else ""

    class _Bar(BarColumn):
        def render(self, task):
            return super().render(task) if task.total is not None else ""

    return Progress(
        SpinnerColumn(), TextColumn("{task.description}"), _Bar(bar_width=24), _Counted(),
        TextColumn("{task.fields[detail]}"), TimeElapsedColumn(), _Remaining(),
        console=Console(file=sys.stderr), transient=True, redirect_stdout=False,
        redirect_stderr=False,
    )
