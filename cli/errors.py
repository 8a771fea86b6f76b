"""One place that turns the project's errors into a sentence on stderr and an exit code.

Exit codes: 2 bad input (an option, a name, a file the user gave or owns: a preferences file, a profile or its
folder), 1 a command that cannot complete (a busy profile, a missing or damaged model, nothing matches, no answer),
130 interrupted. Every command is wrapped in
:func:`guarded`, so a new command gets this mapping for free.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import typer

from robotask.cli.exits import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE  # noqa: F401 (re-exported)
from robotask.cli.text import one_line, visible
from robotask.core.errors import DataError, Interrupted, InvalidInput, ProfileBusy, RobotaskError

F = TypeVar("F", bound=Callable[..., Any])


class UsageError(InvalidInput):
    """Bad input from the user: printed as one line, exit code 2."""


class CommandError(RobotaskError):
    """A command that cannot complete (missing model, nothing matches, no answer): one line, exit code 1."""


def exit_code(exc: RobotaskError) -> int:
    """The exit code of a project error (input errors before data errors: a bad user name is both)."""
    if isinstance(exc, ProfileBusy):
        return EXIT_FAILED
    if isinstance(exc, InvalidInput):
        return EXIT_USAGE
    if isinstance(exc, Interrupted):
        return EXIT_INTERRUPTED
    if isinstance(exc, DataError):
        return EXIT_FAILED
    return EXIT_FAILED


def fail(exc: RobotaskError) -> typer.Exit:
    """Print ``exc`` as one line on stderr; the Exit to raise."""
    typer.echo(f"Error: {visible(one_line(exc))}", err=True)
    return typer.Exit(exit_code(exc))


def guarded(func: F) -> F:
    """Run a command so that user errors become one line on stderr and an exit code, never a traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except RobotaskError as exc:
            raise fail(exc) from None
        except KeyboardInterrupt:
            typer.echo("\nInterrupted.", err=True)
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except BrokenPipeError:  # the reader of our stdout went away (`robotask ... | head`)
            sys.stderr.close()
            raise typer.Exit(EXIT_FAILED) from None
        except OSError as exc:  # what the file system says where no check foresaw it (a full disk mid-write)
            where = f" ({exc.filename})" if exc.filename else ""
            raise fail(DataError(f"{exc.strerror or exc}{where}; files were left as they were")) from None

    return wrapper  # type: ignore[return-value]
