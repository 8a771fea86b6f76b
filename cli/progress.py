"""The progress bar of every long command (episodes, training steps)."""

from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn


def progress_bar(console: Console, status: bool = False, transient: bool = False) -> Progress:
    """The progress bar of long work (episodes, training steps): what, a bar, done of total, time spent and left;
    with ``status``, a task's ``status`` field after it."""
    columns = [
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    ]
    if status:
        columns.append(TextColumn("{task.fields[status]}"))
    return Progress(*columns, console=console, transient=transient)
