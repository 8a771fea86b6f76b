"""What the interaction loop hands out and reads back, as types: how an interaction ended and what a question asks.

Importable without torch, so that the command line can branch on them before any model is loaded. Both are
``StrEnum``: they compare equal to, and serialise as, the words they have always been in JSON.
"""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """How an interaction ended (``Outcome.status``; the agent's refusals add their own reasons)."""

    DONE = "done"
    NOTHING_MATCHES = "nothing-matches"
    NO_ANSWER = "no-answer"
    NONE_WANTED = "none-wanted"
    GAVE_UP = "gave-up"
    OUT_OF_STEPS = "out-of-steps"
    NOT_UNDERSTOOD = "not-understood"


class QuestionKind(StrEnum):
    """What a question asks of the user."""

    CLARIFY = "clarify"
    """Which value of a class: the options are the candidates' values."""
    CONFIRM = "confirm"
    """Is the pick the one wanted (the thesis' protocol)."""
    PICK = "pick"
    """A pick said, not asked about: the user may correct it (a terminal user does not wait)."""
    CONFIRM_READING = "confirm_reading"
    """Is the reading read back the one meant."""
