"""Who answers the loop's questions: a script of answers given in advance, or a simulated user who knows what it
wants (evaluation). A person at a terminal is a User too (``cli/session.py``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.errors import NoAnswer
from robotask.core.kinds import Question, QuestionKind
from robotask.core.resolve import matches


class User(Protocol):
    def answer(self, question: Question) -> str:
        """The reply to ``question`` (NoAnswer where none can be had)."""
        ...


class NoUser:
    """Nobody to ask (the public agent, BabyAI): where the words fit several objects, any of them will do, and the
    learned values take the nearest."""

    def answer(self, question: Question) -> str:
        raise NoAnswer(f"there is nobody to answer: {question}")


class ScriptedUser:
    """Answers given in advance, in order; a confirmation with no answer left is accepted."""

    def __init__(self, answers: list[str]) -> None:
        self.answers = list(answers)

    def answer(self, question: Question) -> str:
        if self.answers:
            return self.answers.pop(0)
        if question.kind == QuestionKind.CONFIRM:
            return ""
        raise NoAnswer(f"an answer is needed for: {question}")


class SimulatedUser:
    """Knows the object it wants and answers truthfully (evaluation); ``phrase`` words its answers."""

    def __init__(self, wanted: ObjectDesc, voc: Vocabulary, phrase: Callable[[str], str] | None = None) -> None:
        self.wanted, self.voc = wanted, voc
        self.phrase = phrase or (lambda value: value)

    def answer(self, question: Question) -> str:
        if question.kind in (QuestionKind.CONFIRM, QuestionKind.PICK):  # turned down when it is not the one
            return "" if question.pick == self.wanted else "no"
        if question.kind == QuestionKind.CONFIRM_READING:
            return "yes" if question.reading is None or matches(question.reading, self.wanted, self.voc) else "no"
        for cls in self.voc.classes:
            if question.options and all(o in cls.values for o in question.options):
                return self.phrase(self.wanted.value(cls.name))
        return "either"
