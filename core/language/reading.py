"""What the reader makes of a request: each word classified, and the reading (an expression, or why there is none)."""

from __future__ import annotations

from dataclasses import dataclass, field

from robotask.core.expr import Expr
from robotask.core.kinds import ErrorKind, WordKind


@dataclass
class Word:
    """One word of a request, as the reader takes it: its kind and, for an attribute word, the class and value it
    names."""

    kind: WordKind
    text: str
    cls: str | None = None
    value: str | None = None


@dataclass
class Reading:
    """The reader's outcome for one text."""

    expression: Expr | None = None
    """The meaning (None: no reading)."""
    no_preference: bool = False
    error_kind: ErrorKind | None = None
    """Why there is no reading."""
    words: list[str] = field(default_factory=list)
    """The words that caused the error (the relation, the verb, the unknown words)."""
    operators: bool = False
    """Whether the reading used NOT or OR (where the T5 is weakest)."""
    guessed: dict[str, str] = field(default_factory=dict)
    """Words read as clipped or misspelt attribute words ("bx": box, "metle": metal): a reading to be read back, never
    acted on at once."""
    skipped: list[str] = field(default_factory=list)
    """Unknown ordinary words left out of the reading ("the green ball this time", "the shiny key"): a reading to be
    read back with the words named, never acted on at once."""
