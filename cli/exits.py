"""The exit codes of every command (importable before anything else, as the console script's entry point needs)."""

EXIT_FAILED = 1
"""A command that cannot complete: a busy profile, a missing or damaged model, nothing matches, no answer."""
EXIT_USAGE = 2
"""Bad input: an option, a name, a file the user gave or owns."""
EXIT_INTERRUPTED = 130
"""Interrupted (Ctrl-C)."""
