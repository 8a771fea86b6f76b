"""The loop's side of the conversation in one interaction: a reading read back, clarifying questions and their
answers, a pick said or asked about. What is asked and answered is recorded in the interaction's Outcome."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.errors import NoAnswer
from robotask.core.expr import Expr, Token, canonical, conjoin
from robotask.core.kinds import ErrorKind, EventKind, Outcome, Question, QuestionKind, Status
from robotask.core.language.model import Translation
from robotask.core.language.task import Verb
from robotask.core.language.vocabulary import NO, YES, example_for
from robotask.core.loop.phrasing import describe_expression, how_to_correct, named_classes, say_expression
from robotask.core.loop.users import User
from robotask.core.profile import Profile
from robotask.core.questions import differing_classes, options
from robotask.core.resolve import best_class, matches

MAX_ASKS = 3
MAX_EMPTY = 5
"""Empty answers to one question that are asked again before they count as tries."""
WAY_OUT = ' (or say "neither")'
"""Said after a question that a try did not answer: how to stop without choosing."""

Places = Callable[[Expr, list[ObjectDesc], Translation], "list[ObjectDesc] | None"]
"""The candidates an answer by place picks (None: the answer names no place)."""
Asked = tuple[Expr, list[ObjectDesc]]
"""The expression narrowed by an answer, and the candidates it leaves."""


@dataclass
class Dialogue:
    user: User
    translate: Callable[[str], Translation]
    voc: Vocabulary
    outcome: Outcome
    emit: Callable[[EventKind, str], None]
    places: Places
    shown: set[str] = field(default_factory=set)
    """The classes the user named, answered or confirmed (what a profile may count)."""
    left_open: set[str] = field(default_factory=set)
    """The classes the user answered "either" about."""
    anchor_of: str | None = None
    """Set while the anchor of a put next to is chosen: the object put (its questions ask "next to which ...")."""
    lead: str = ""
    """Said before the next question (once), e.g. why it is asked: "I can't see a key on your left."."""

    def confirmed(self, tr: Translation, tries: int = 2) -> Translation:
        """A reading marked for confirmation read back to the user: yes (or Enter) acts on it, no asks for another
        wording, anything else is that other wording (translated and, if need be, confirmed in turn)."""
        out = self.outcome
        while tr.ok and tr.confirm and tries > 0:
            tries -= 1
            reading = tr.expression
            said = "anything at all" if reading is None else say_expression(reading, self.voc)
            question = Question(
                f"{_left_out(tr.unknown_words)}You'd like {said}, right? (Enter or yes acts on it; no, "
                "or say it another way)",
                QuestionKind.CONFIRM_READING,
                reading=reading,
            )
            out.confirmations += 1
            try:
                reply = self.user.answer(question)
            except NoAnswer:
                reply = "no"
            words = reply.strip().lower().strip("!.").split()
            if not words or words[0] in YES:
                tr.confirm = False
                out.confirmed_reading = None if reading is None else str(canonical(reading, self.voc))
                return tr
            if words[0] in NO and len(words) <= 2:
                return _refused(tr.text, "Then please say it another way")
            out.answers.append(reply)
            tr = self.translate(reply)
        if tr.ok and tr.confirm:
            return _refused(tr.text, "I am still not sure what you mean: please say it another way")
        return tr

    def put(self, question: Question) -> str | None:
        """Ask ``question`` (recorded in the outcome); the reply, or None when none can be had (status set)."""
        out = self.outcome
        out.questions.append(str(question))
        self.emit(EventKind.QUESTION, str(question))
        try:
            return self.user.answer(question)
        except NoAnswer as exc:
            out.end(Status.NO_ANSWER, str(exc))
            return None

    def yes(self, text: str, pick: ObjectDesc) -> bool:
        """Ask a yes-or-no question about ``pick`` (an empty answer is yes)."""
        reply = self.put(Question(text, QuestionKind.CONFIRM, pick=pick))
        if reply is None:
            return False
        self.outcome.answers.append(reply)
        words = reply.strip().lower().strip("!.").replace(",", " ").split()
        return not words or words[0] in YES

    def anchor_named(self) -> Translation | None:
        """ "Put it next to it": ask next to which object, until an answer names one (None: no usable answer,
        status set)."""
        for _ in range(MAX_ASKS):
            reply = self.put(Question('Next to which object? Name it, e.g. "the red box".', QuestionKind.ANCHOR))
            if reply is None:
                return None
            self.outcome.answers.append(reply)
            tr = self.translate(reply)
            if (
                tr.ok
                and (tr.expression is not None or tr.no_preference)
                and (tr.task is None or tr.task.verb is Verb.PICK_UP)
            ):
                return tr
        self.outcome.end(
            Status.GAVE_UP, f"I still don't know next to which object after {MAX_ASKS} tries, so I stopped."
        )
        return None

    def ask(self, expr: Expr, cands: list[ObjectDesc], profile: Profile) -> tuple[ObjectDesc | None, None, Expr]:
        """Ask until one candidate is left, each question about the class with the fewest expected follow-ups."""
        while len(set(cands)) > 1:
            asked = self.ask_one(expr, cands, best_class(cands, self.voc, profile))
            if asked is None:
                return None, None, expr
            expr, cands = asked
        return cands[0], None, expr

    def ask_one(self, expr: Expr, cands: list[ObjectDesc], cls: str) -> Asked | None:
        """Ask about ``cls`` (up to MAX_ASKS tries): the narrowed expression and candidates ("either": the nearest
        alone), or None when there was no usable answer (status set)."""
        out = self.outcome
        opts = options(cands, cls, self.voc)
        asking = (
            self.voc.attribute_class(cls).question(opts)
            if self.anchor_of is None
            else _next_to_which(cands, cls, opts, self.voc)
        )
        question = Question(f"{self.lead} {asking}".strip(), QuestionKind.CLARIFY, opts)
        self.lead = ""
        tries = empties = 0
        while tries < MAX_ASKS:
            reply = self.put(question)
            if reply is None:
                return None
            if not reply.strip() and empties < MAX_EMPTY:  # an empty Enter asks again without using a try
                empties += 1
                out.questions.pop()
                question = Question(asking, QuestionKind.CLARIFY, opts)
                continue
            tries += 1
            out.answers.append(reply)
            tr = self.translate(reply)
            settled, lead = self._answered(expr, cands, cls, tr)
            if settled is not None or lead is None:
                return settled
            question = Question(f"{lead} {asking}{WAY_OUT}", QuestionKind.CLARIFY, opts)
        out.end(Status.GAVE_UP, f"I still don't know which one you mean after {MAX_ASKS} tries, so I stopped.")
        return None

    def _answered(
        self, expr: Expr, cands: list[ObjectDesc], cls: str, tr: Translation
    ) -> tuple[Asked | None, str | None]:
        """What one answer settles (the narrowed expression and candidates), else why it did not, said before the
        question is asked again (None: the person wants none of them, status set)."""
        out = self.outcome
        fit = f"{'Both' if len(set(cands)) == 2 else 'All of them'} fit {tr.text.strip()!r}."
        by_place = self.places(expr, cands, tr)
        if by_place is not None:  # "the left one", "the one nearest you": the candidates in that place
            if by_place and len(set(by_place)) < len(set(cands)):
                if len(set(by_place)) == 1:
                    return (conjoin(expr, *self._tokens(by_place[0])), by_place), ""
                return (expr, by_place), ""
            assert tr.task is not None  # an answer by place has its task
            where = tr.task.describe("one").removeprefix("pick up ")
            return None, (f"None of them is {where} that I can tell." if not by_place else fit)
        if tr.ok and tr.no_preference:
            nearest = cands[0]  # candidates are ordered by value: the nearest first
            self.left_open |= set(differing_classes(cands, self.voc))
            return (conjoin(expr, *self._tokens(nearest)), [nearest]), ""
        if tr.error_kind == ErrorKind.NONE_WANTED:
            out.end(Status.NONE_WANTED, "Then none of these: tell me what you would like instead.")
            return None, None
        if not tr.ok or tr.expression is None:
            out.translation_errors += 1
            opts = options(cands, cls, self.voc)
            said = example_for(tr.error or "I did not get that", opts[0], cls == "type")
            return None, f"Sorry, {said}{'' if said[-1] in '.?!' else '.'}"
        # the answer picks among the candidates the values found; it must leave some and drop some
        left = [c for c in cands if matches(tr.expression, c, self.voc)]
        if left and len(set(left)) < len(set(cands)):
            self.shown |= set(named_classes(tr.expression, self.voc))
            return (conjoin(expr, tr.expression), left), ""
        if left:
            return None, fit
        words = describe_expression(tr.expression, self.voc).split(" ", 1)[1]  # "green object", "red key"
        words = words.removesuffix(" object") + " one" if words.endswith(" object") else words
        return None, f"There is no {words} among them."

    def pick_reply(
        self,
        picked: ObjectDesc,
        reason: str,
        cands: list[ObjectDesc],
        confirm: bool,
        open_classes: set[str],
        done: str | None = None,
    ) -> str:
        """A pick the words did not fully specify, put to the user: asked about (``confirm``, the thesis' protocol)
        or said with its reason and the way to change it; the user's reply. ``done``: what was done, in words
        (default "I picked up the ...")."""
        out = self.outcome
        done = done or f"I picked up the {picked.words()}"
        if confirm:
            out.confirmations += 1
            return self.user.answer(
                Question(
                    f"{done}{reason}. Is that the one you wanted? (Enter accepts, or say which one)",
                    QuestionKind.CONFIRM,
                    pick=picked,
                )
            )
        announced = [c for c in open_classes if c not in self.shown]
        if self.anchor_of is None:
            out.announced = announced
        else:
            out.anchor_announced = announced
        return self.user.answer(
            Question(f"{done}{reason}. {how_to_correct(picked, cands, self.voc)}", QuestionKind.PICK, pick=picked)
        )

    def _tokens(self, desc: ObjectDesc) -> list[Token]:
        return [Token(t) for t in self.voc.full_expression_tokens(desc)]


def _next_to_which(cands: list[ObjectDesc], cls: str, opts: list[str], voc: Vocabulary) -> str:
    """The question about the anchor of a put next to: "Next to which box: the red or the blue one?"."""
    listed = [f"the {o}" for o in opts]
    said = listed[0] if len(listed) == 1 else ", ".join(listed[:-1]) + " or " + listed[-1]
    if cls == "type":
        return f"Next to which one: {said}?"
    types = {c.type for c in cands}
    noun = types.pop() if len(types) == 1 else "object"
    return f"Next to which {noun}: {said} one?"


def _refused(text: str, error: str) -> Translation:
    """A translation the user turned down or that stayed unsure."""
    return Translation(text, None, [], 0.0, error=error)


def _left_out(words: list[str]) -> str:
    """The unknown words a reading left out, said before it is read back ("" when none)."""
    if not words:
        return ""
    listed = ", ".join(f"'{w}'" for w in words)
    many = len(words) > 1
    return f"I don't know the word{'s' if many else ''} {listed}, so I left {'them' if many else 'it'} out. "
