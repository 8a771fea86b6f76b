"""The console script's entry point: Ctrl-C from the first instruction on is one line and exit code 130.

Importing the commands takes a moment; an interrupt that lands during it would otherwise end in a traceback, so
this module imports nothing of robotask's before it can catch one.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from robotask.cli.exits import EXIT_INTERRUPTED

_held = 0
_pending: list[bool] = []
_previous_handler = None


def _record(signum: int, frame: object) -> None:
    _pending.append(True)


@contextmanager
def _sigint_held() -> Iterator[None]:
    """Ctrl-C waits until the outermost such block is done, then arrives as usual (as KeyboardInterrupt).

    Blocking the signal in this thread is not enough: another thread (a library's) may take it, and Python then
    runs its handler here all the same. So the handler only records the interrupt while the block runs."""
    global _held, _previous_handler
    outermost = _held == 0 and threading.current_thread() is threading.main_thread()
    if outermost:
        _previous_handler = signal.signal(signal.SIGINT, _record)
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    _held += 1
    try:
        yield
    finally:
        _held -= 1
        if outermost:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # a signal held back arrives: recorded
            signal.signal(signal.SIGINT, _previous_handler)
            if _pending:
                _pending.clear()
                if _previous_handler is signal.default_int_handler:
                    raise KeyboardInterrupt
                if callable(_previous_handler):
                    _previous_handler(signal.SIGINT, None)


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
    finally:
        # the command is done (its output written, its exit code chosen): an interrupt now, while the interpreter
        # shuts down, would end the process by the signal instead of with that code
        signal.signal(signal.SIGINT, signal.SIG_IGN)
