"""The console script's entry point: Ctrl-C from the first instruction on is one line and exit code 130.

Importing the commands takes a moment; an interrupt that lands during it would otherwise end in a traceback, so
this module imports nothing of robotask's before it can catch one.
"""

from __future__ import annotations

import sys

EXIT_INTERRUPTED = 130


def _interrupted() -> None:
    sys.stderr.write("\nInterrupted.\n")
    raise SystemExit(EXIT_INTERRUPTED)


def main() -> None:
    """Run the ``robotask`` command."""
    try:
        from robotask.cli.app import main as run

        run()
    except KeyboardInterrupt:
        _interrupted()
