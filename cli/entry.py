"""The console script's entry point: Ctrl-C from the first instruction on is one line and exit code 130.

Importing the commands takes a moment; an interrupt that lands during it would otherwise end in a traceback, so
this module imports nothing of robotask's before it can catch one.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager

from robotask.cli.exits import EXIT_INTERRUPTED


_held = 0


@contextmanager
def _sigint_held() -> Iterator[None]:
    """Ctrl-C waits until the outermost such block is done, then arrives as usual (as KeyboardInterrupt)."""
    global _held
    if _held == 0:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    _held += 1
    try:
        yield
    finally:
        _held -= 1
        if _held == 0:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _interrupted() -> None:
    sys.stderr.write("\nInterrupted.\n")
    raise SystemExit(EXIT_INTERRUPTED)


def main() -> None:
    """Run the ``robotask`` command."""
    try:
        from robotask.core.import_hooks import around_import

        # an interrupt inside torch's C++ start-up (its import, or a module of it imported later) would abort the
        # process instead of raising KeyboardInterrupt
        around_import("torch", _sigint_held, package=True)
        from robotask.cli.app import main as run

        run()
    except KeyboardInterrupt:
        _interrupted()
