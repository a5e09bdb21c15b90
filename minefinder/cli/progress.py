"""Rich progress bars on stderr, as the callbacks the library's long-running calls accept."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator


@contextlib.contextmanager
def simulation_bar(enabled: bool = True) -> Iterator[Callable[[int, int], None] | None]:
    """A transient bar for :func:`minefinder.forward.simulate`'s ``progress(steps_done, steps_total)``."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(TextColumn("simulating"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                   TimeRemainingColumn(), console=Console(stderr=True), transient=True)
    task = None

    def update(done: int, total: int) -> None:
        nonlocal task
        if task is None:
            task = bar.add_task("simulate", total=total)
        bar.update(task, completed=done)

    with bar:
        yield update


@contextlib.contextmanager
def sweep_bar(enabled: bool = True, description: str = "calibrating", unit: str = "runs", digits: int = 1
              ) -> Iterator[Callable[[int, int, int], None] | None]:
    """A bar with rate and ETA for a sweep's ``progress(done, total, fresh)`` (:func:`minefinder.calibrate.calibrate`,
    :func:`minefinder.survey.run`): ``fresh`` items done in this process give the rate in ``unit``/s."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                               TimeRemainingColumn)

    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                   TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"),
                   TimeRemainingColumn(), console=Console(stderr=True), transient=False)
    start = time.perf_counter()
    task = None

    def update(done: int, total: int, fresh: int) -> None:
        nonlocal task
        if task is None:
            task = bar.add_task(description, total=total, completed=done, rate="")
        elapsed = time.perf_counter() - start
        rate = f"{fresh / elapsed:.{digits}f} {unit}/s" if elapsed > 0 and fresh else ""
        bar.update(task, completed=done, rate=rate)

    with bar:
        yield update


#: Seconds an estimate runs before its stage is shown: quick ones finish without a flicker.
SHOW_AFTER = 1.0


@contextlib.contextmanager
def stage_spinner(enabled: bool = True, show_after: float = SHOW_AFTER
                  ) -> Iterator[Callable[[int, str], None] | None]:
    """A transient spinner on stderr naming the current stage of an estimate (its ``progress(stage, name)``).

    Shown only when ``enabled`` and stderr is a terminal, and only once the work has run ``show_after`` seconds;
    it disappears when the block ends. Disabled, the callback still records the stage (the spinner has no
    effect on what the command prints).
    """
    import sys

    if not enabled or not sys.stderr.isatty():
        yield None
        return
    import threading

    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    # stderr lines written meanwhile print above the spinner; stdout is left alone (it carries the results)
    bar = Progress(SpinnerColumn(), TextColumn("estimating: {task.description}"), TimeElapsedColumn(),
                   console=Console(stderr=True), transient=True, redirect_stdout=False)
    task = bar.add_task("starting", total=None)
    timer = threading.Timer(show_after, bar.start)
    timer.daemon = True

    def update(stage: int, name: str) -> None:
        bar.update(task, description=name)

    timer.start()
    try:
        yield update
    finally:
        timer.cancel()
        timer.join()
        bar.stop()
