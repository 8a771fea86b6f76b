"""What the interaction loop hands out and reads back, as types: how an interaction ended, what a question asks,
what the loop reports on the way and why a translation was refused; the question, event and outcome themselves.

Importable without torch, so that the command line can branch on them before any model is loaded. The kinds are
``StrEnum``: they compare equal to, and serialise as, the words they have always been in JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from robotask.core.attributes import ObjectDesc


class Status(StrEnum):
    """How an interaction ended (``Outcome.status``, and the reason of the public agent's refusals)."""

    DONE = "done"
    NOTHING_MATCHES = "nothing-matches"
    """Nothing the words fit can be seen here."""
    NOTHING_IN_PLACE = "nothing-in-place"
    """Something the words fit is here, but none in the place the words say."""
    UNREACHABLE = "unreachable"
    """What the words fit is seen but cannot be reached within the steps left."""
    NOTHING_CARRIED = "nothing-carried"
    """A verb that needs what the robot holds ("drop it", "put it next to the box") while it holds nothing."""
    SAME_OBJECT = "same-object"
    """Put next to itself: the anchor's words name the object's own."""
    NO_ANSWER = "no-answer"
    NONE_WANTED = "none-wanted"
    GAVE_UP = "gave-up"
    OUT_OF_STEPS = "out-of-steps"
    NOT_UNDERSTOOD = "not-understood"
    UNSUPPORTED_VERB = "verb"
    """A verb robotask cannot carry out ("open the box")."""
    UNSURE = "unsure"
    """The two readings differ and there is nobody to ask (the public agent)."""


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
    ANCHOR = "anchor"
    """Next to which object ("put it next to it"): the answer names the anchor."""


class EventKind(StrEnum):
    """What an :class:`Event` of the interaction loop reports (a screen shows each kind its own way)."""

    CANDIDATES = "candidates"
    """The objects the learned values say the words fit."""
    QUESTION = "question"
    STEP = "step"
    """One action taken (its words in the text)."""
    PICKUP = "pickup"
    DROP = "drop"
    """Something put down again, with why."""
    MESSAGE = "message"
    """A remark on the way (a correction that fits nothing here)."""
    OUTCOME = "outcome"
    """How the interaction ended, in words."""


class ErrorKind(StrEnum):
    """Why a translation was refused or held back (``Translation.error_kind``, ``translate --json``)."""

    INVALID_TEXT = "invalid_text"
    EMPTY = "empty"
    NOT_AN_INSTRUCTION = "not_an_instruction"
    UNKNOWN_WORD = "unknown_word"
    NONE_WANTED = "none_wanted"
    """"none of them": the person wants none of the candidates."""
    TWO_OBJECTS = "two_objects"
    UNSUPPORTED_RELATION = "unsupported_relation"
    UNSUPPORTED_HISTORY = "unsupported_history"
    UNSUPPORTED_VERB = "unsupported_verb"
    UNSURE = "unsure"
    """The translator is not confident and the reader does not settle it."""


@dataclass
class Question:
    """What the loop puts to the user: its text, what it asks (``kind``), and what the user needs to answer it."""

    text: str
    kind: QuestionKind = QuestionKind.CLARIFY
    options: list[str] = field(default_factory=list)
    """CLARIFY: the candidates' values of the class asked about."""
    reading: Any = None
    """CONFIRM_READING: the expression read back (None: anything at all)."""
    pick: ObjectDesc | None = None
    """CONFIRM / PICK: the object picked up."""

    def __str__(self) -> str:
        return self.text


@dataclass
class Event:
    """What the loop reports on the way (``text`` in words; ``data`` what a screen may use, e.g. the action)."""

    kind: EventKind
    text: str
    data: dict = field(default_factory=dict)


@dataclass
class Outcome:
    """How one interaction went: what was understood, asked, answered, picked and said."""

    instruction: str
    expression: str | None
    candidates: list[ObjectDesc]
    questions: list[str] = field(default_factory=list)
    answers: list[str] = field(default_factory=list)
    picked: ObjectDesc | None = None
    steps: int = 0
    wrong_pickups: int = 0
    translation_errors: int = 0
    status: Status = Status.DONE
    message: str = ""
    confirmations: int = 0
    """Readings and picks read back for the user to accept (counted apart from questions)."""
    confirmed_reading: str | None = None
    """The reading of the instruction the user confirmed, when it was read back."""
    first_pick: ObjectDesc | None = None
    """The first object picked up (None: nothing was)."""
    shown: list[str] = field(default_factory=list)
    """The classes whose value of ``picked`` the user named, answered or confirmed (what a profile may count)."""
    announced: list[str] | None = None
    """Where the pick was said rather than asked about (the risk rule): the classes the person left open, which
    count once the person goes on without correcting it (None: the pick was asked about or confirmed)."""
    held: ObjectDesc | None = None
    """What the robot held when asked to put it somewhere ("put it next to the box"; chosen at an earlier turn)."""
    verb: str = "pick up"
    """What was asked for (a :class:`robotask.core.language.task.Verb`'s words)."""
    anchor: ObjectDesc | None = None
    """Put next to: the object the pick was put next to."""
    anchor_candidates: list[ObjectDesc] = field(default_factory=list)
    """Put next to: the objects the anchor's words fit."""
    anchor_shown: list[str] = field(default_factory=list)
    """The classes of ``anchor`` the user named, answered or confirmed."""
    anchor_announced: list[str] | None = None
    """As ``announced``, for an anchor chosen without asking."""

    def end(self, status: Status, message: str) -> None:
        self.status, self.message = status, message

    def counted(self) -> list[str]:
        """The classes a profile counts once the person goes on: what they named, answered or confirmed, and what a
        pick said rather than asked about left open (not corrected, so accepted)."""
        return [*self.shown, *(c for c in (self.announced or []) if c not in self.shown)]

    def anchor_counted(self) -> list[str]:
        """As :meth:`counted`, for the anchor of a put next to."""
        return [*self.anchor_shown, *(c for c in (self.anchor_announced or []) if c not in self.anchor_shown)]

    @property
    def said_not_asked(self) -> bool:
        """Whether a pick the words left open was said rather than asked about (the next turn may correct it)."""
        return self.announced is not None or self.anchor_announced is not None

    def as_json(self, profile_updated: bool) -> dict:
        return {
            "instruction": self.instruction,
            "expression": self.expression,
            "candidates": [c.as_dict() for c in self.candidates],
            "questions": self.questions,
            "answers": self.answers,
            "picked": None if self.picked is None else self.picked.as_dict(),
            "steps": self.steps,
            "wrong_pickups": self.wrong_pickups,
            "status": self.status,
            "message": self.message,
            "confirmations": self.confirmations,
            "confirmed_reading": self.confirmed_reading,
            "shown": self.shown,
            "profile_updated": profile_updated,
            "verb": self.verb,
            "held": None if self.held is None else self.held.as_dict(),
            "anchor": None if self.anchor is None else self.anchor.as_dict(),
            "anchor_candidates": [c.as_dict() for c in self.anchor_candidates],
            "anchor_shown": self.anchor_shown,
        }


class WordKind(StrEnum):
    """What one word of a request is to the rule-based reader."""

    ATTRIBUTE = "attr"
    """A word that names an attribute value (a colour, a type, a material), a typo of one included."""
    HEAD = "head"
    """The head of a noun phrase that names no type ("one", "thing")."""
    OR = "or"
    NOT = "not"
    """A negator ("not", "no", "without", "except", ...)."""
    NON = "non"
    """The prefix "non-", negating the attribute word after it."""
    LIKEWISE = "likewise"
    """A type noun that shares the attributes of the one before it ("a red ball or key")."""
    SEPARATOR = "sep"
    """Punctuation, "and", "but", "while", "with": what joins noun phrases."""
    REPAIR = "repair"
    """A self-correction ("sorry", "I mean"): what follows replaces what came before."""
    IGNORE = "ignore"
    """A word that never names an object or an attribute of one (a verb of fetching, a pronoun, "please")."""
    UNKNOWN = "unknown"
