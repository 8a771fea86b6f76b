"""The one way settings state their ranges: each config's table of :class:`Range` serves the checks before a run,
the command-line options generated from the config, and the checks of a manifest that records the config."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from robotask.core.errors import InvalidInput


@dataclass(frozen=True)
class Range:
    """The numbers a setting may take: ``lo`` to ``hi`` inclusive (None: unbounded), an end left out where
    ``open_lo`` / ``open_hi`` (a discount in (0, 1])."""

    lo: float | None = None
    hi: float | None = None
    open_lo: bool = False
    open_hi: bool = False

    def __contains__(self, value: Any) -> bool:
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            return False
        if self.lo is not None and (value < self.lo or (self.open_lo and value == self.lo)):
            return False
        return self.hi is None or (value < self.hi or (not self.open_hi and value == self.hi))

    def describe(self) -> str:
        """The range in words: "between 2 and 1024", "at least 1", "in (0, 1]"."""
        if self.open_lo or self.open_hi:
            lo, hi = ("-inf" if self.lo is None else f"{self.lo:g}"), ("inf" if self.hi is None else f"{self.hi:g}")
            return f"in {'(' if self.open_lo else '['}{lo}, {hi}{')' if self.open_hi or self.hi is None else ']'}"
        if self.lo is not None and self.hi is not None:
            return f"between {self.lo:g} and {self.hi:g}"
        return f"at least {self.lo:g}" if self.lo is not None else f"at most {self.hi:g}"


def check_ranges(config: Any, ranges: Mapping[str, Range], what: str) -> None:
    """Refuse a config (a dataclass) whose numeric settings fall outside ``ranges`` (InvalidInput naming it)."""
    for name, allowed in ranges.items():
        value = getattr(config, name)
        if value is not None and value not in allowed:
            raise InvalidInput(f"the {what} setting {name} must be {allowed.describe()}, not {value!r}")


def range_checks(ranges: Mapping[str, Range]) -> dict:
    """The ranges as the predicates a manifest check takes (:func:`robotask.core.artifacts.check_fields`)."""
    return {name: allowed.__contains__ for name, allowed in ranges.items()}
