"""Progress reporting: a callback type, and a bar drawn only on a terminal."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager

#: Called with the fraction of the work done, 0.0 … 1.0.
ProgressCallback = Callable[[float], None]


def no_progress(_fraction: float) -> None:
    """A progress callback that ignores every report."""


@contextmanager
def progress_bar(label: str, enabled: bool | None = None) -> Iterator[ProgressCallback]:
    """Yield a progress callback; draws a bar on stderr only when stderr is a terminal."""
    show = sys.stderr.isatty() if enabled is None else enabled
    if not show:
        yield no_progress
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        transient=True,
        console=Console(stderr=True),
    ) as bar:
        task = bar.add_task(label, total=1.0)
        yield lambda fraction: bar.update(task, completed=max(0.0, min(1.0, fraction)))
