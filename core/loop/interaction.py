"""The interaction loop that serves people (`say`, `chat`) and evaluation alike; only the User differs.

translate -> compose the learned values -> satisfiable goals -> resolve (profile / question / random) -> act ->
feedback and correction -> profile update. The conversation itself is :mod:`robotask.core.loop.dialogue`'s.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Generator
from dataclasses import dataclass, field

import torch

from robotask.core.loop.acting import Actor, Environment
from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.loop.batching import ValueRequest, Values, drive
from robotask.core.loop.dialogue import Dialogue
from robotask.core.errors import NoAnswer
from robotask.core.expr import Expr, Or, Token, canonical, conjoin
from robotask.core.kinds import ErrorKind, Event, EventKind, Outcome, Question, QuestionKind, Status
from robotask.core.language.model import Translation
from robotask.core.loop.phrasing import (
    correction_text, describe_expression, is_rejection, named_classes, say_expression,
)
from robotask.core.profile import Profile
from robotask.core.questions import differing_classes
from robotask.core.rules import Rule, ThesisRule, pick_reason
from robotask.core.strategies import Choice
from robotask.core.strategies import strategy as strategy_named
from robotask.core.loop.users import ScriptedUser, SimulatedUser, User

__all__ = ["Interaction", "ValueRequest", "drive", "Event", "EventKind", "Outcome", "Question", "QuestionKind",
           "NoAnswer", "User", "ScriptedUser", "SimulatedUser", "correction_text", "describe_expression",
           "is_rejection", "pick_reason", "say_expression", "ErrorKind", "Status"]


@dataclass
class Interaction:
    """One instruction in one scene. ``env`` is a PickupEnv already reset to the scene."""

    env: Environment
    values: Values
    translate: Callable[[str], Translation]
    user: User
    profile: Profile
    strategy: str = "up+q"
    rng: random.Random = field(default_factory=random.Random)
    on_event: Callable[[Event], None] | None = None
    max_steps: int | None = None
    """The step budget (default: the world's, 20 in the 5x5 room)."""
    rule: Rule = field(default_factory=ThesisRule)
    """When the profile picks without asking (:mod:`robotask.core.rules`)."""
    preferences: dict[str, dict[str, float]] | None = None
    """The risk rule's value probabilities per class (default: the profile's posterior with Jeffreys' prior)."""
    prior_source: str = "uniform"
    """Where the risk rule's prior came from ('uniform' or 'population'), for the words that explain a pick."""
    confirm_picks: bool | None = None
    """A pick the words did not fully specify: asked about ("Is that the one you wanted?", the thesis' protocol)
    or said with the way to change it, the person correcting it if need be. None: asked under the thesis rule,
    said under the others. ``say`` and ``chat`` always say it."""

    def __post_init__(self) -> None:
        self.voc: Vocabulary = self.values.voc
        self._strategy = strategy_named(self.strategy)
        self.budget: int = self.values.spec.budget if self.max_steps is None else self.max_steps
        self.actor = Actor(self.env, self.values, self.budget, self._emit)
        self.outcome = Outcome("", None, [])
        self.talk = self._dialogue()

    def _dialogue(self) -> Dialogue:
        return Dialogue(self.user, self.translate, self.voc, self.outcome, self._emit, self.actor.in_place)

    def _candidates(self, expr: Expr) -> Generator[ValueRequest, object, list[ObjectDesc]]:
        return (yield from self.actor.candidates(expr, self.budget - self.outcome.steps))

    def _emit(self, kind: EventKind, text: str, **data) -> None:
        if self.on_event:
            self.on_event(Event(kind, text, data))

    def run(self, instruction: str, expression: Expr | None = None, translation: Translation | None = None) -> Outcome:
        """Carry out ``instruction`` (translated unless ``expression`` or its ``translation`` is given)."""
        return drive([self.steps(instruction, expression, translation)])[0]

    def steps(self, instruction: str, expression: Expr | None = None,
              translation: Translation | None = None) -> Generator[ValueRequest, torch.Tensor, Outcome]:
        """:meth:`run` as a generator that yields a :class:`ValueRequest` whenever it needs values, so that many
        interactions can share one forward pass (:func:`drive`)."""
        out = self.outcome = Outcome(instruction, None, [])
        self.talk = self._dialogue()
        if expression is None:
            expression = self._understood(translation or self.translate(instruction))
            if expression is None:
                return out
        expr = canonical(expression, self.voc)
        self.talk.shown = set(named_classes(expr, self.voc))
        cands = yield from self._candidates(expr)
        out.candidates, out.expression = cands, str(expr)
        if not cands:
            what = describe_expression(expr, self.voc)
            out.end(Status.NOTHING_MATCHES, f"I can see {what} but cannot reach it." if self.actor.sees(expr)
                    else f"I can't see {what} here.")
            self._emit(EventKind.OUTCOME, out.message)
            return out
        self._emit(EventKind.CANDIDATES, f"{len(cands)} candidate(s): " + ", ".join(c.words() for c in cands), candidates=cands)
        open_classes = set(differing_classes(cands, self.voc))  # what the words left open
        rejected = yield from self._pursue(expr, open_classes)
        self._settle(open_classes, rejected)
        return out

    def _understood(self, tr: Translation) -> Expr | None:
        """The expression of a translation (read back first where it asks to be); None: not one to act on here
        (status set)."""
        out = self.outcome
        tr = self.talk.confirmed(tr)
        if tr.ok and tr.no_preference:  # "anything": any object will do
            tr.expression = Or(tuple(Token(t) for t, c in self.voc.token_class.items() if c == "type"))
        if tr.ok and tr.task is not None:
            out.end(Status.NOT_UNDERSTOOD, f"'{tr.task.describe()}' needs the agent (robotask.core.loop.agent): this loop picks things up")
        elif not tr.ok or tr.expression is None:
            out.end(Status.NOT_UNDERSTOOD, tr.error or "that is not an object to pick up")
            out.translation_errors += 1
        else:
            return tr.expression
        self._emit(EventKind.OUTCOME, out.message)
        return None

    def _pursue(self, expr: Expr, open_classes: set[str]) -> Generator[ValueRequest, torch.Tensor, list[ObjectDesc]]:
        """Choose, act, and take the user's correction, until a pick stands or the steps run out (status set);
        returns the picks the user turned down."""
        out = self.outcome
        rejected: list[ObjectDesc] = []
        ask_next = self._strategy.asks_first
        while out.steps < self.budget:
            cands = [c for c in (yield from self._candidates(expr)) if c not in rejected]
            if not cands:
                out.end(Status.GAVE_UP, "nothing else here fits what you asked for.")
                return rejected
            target, reason, expr = self._resolve(expr, cands, ask_next)
            if target is None:
                return rejected  # no answer / gave up, status already set
            acted = expr if reason is None else conjoin(expr, *[Token(t) for t in self.voc.full_expression_tokens(target)])
            out.expression = str(canonical(acted, self.voc))
            picked = yield from self.actor.fetch(target, out)
            if out.first_pick is None:
                out.first_pick = picked
            if picked is None:
                out.end(Status.OUT_OF_STEPS, f"I ran out of steps before reaching the {target.words()}.")
                return rejected
            if picked != target:
                # the agent holds something it did not aim for (what it holds is part of its observation, the goal
                # buffer): put it back and try again
                out.wrong_pickups += 1
                if not self.actor.drop(out, f"That is the {picked.words()}, not the {target.words()}: I put it down again."):
                    out.end(Status.OUT_OF_STEPS, f"I picked up the {picked.words()} by mistake and ran out of steps.")
                    return rejected
                continue
            confirm = self.rule.thesis_protocol if self.confirm_picks is None else self.confirm_picks
            reply = "" if reason is None else self.talk.pick_reply(picked, reason, cands, confirm, open_classes)
            if reason is None or not is_rejection(reply):
                out.picked = picked
                out.end(Status.DONE, f"I picked up the {picked.words()}.")
                return rejected
            out.answers.append(reply)
            out.wrong_pickups += 1
            out.announced = None  # turned down: what it left open is not accepted
            rejected.append(picked)
            if not self.actor.drop(out, f"Sorry. I put the {picked.words()} down again."):
                out.end(Status.OUT_OF_STEPS, f"I ran out of steps holding the {picked.words()}.")
                return rejected
            expr, ask_next = yield from self._corrected(expr, reply, rejected)
        out.end(Status.OUT_OF_STEPS, "I ran out of steps.")
        return rejected

    def _corrected(self, expr: Expr, reply: str, rejected: list[ObjectDesc]) -> Generator[ValueRequest, torch.Tensor, tuple[Expr, bool]]:
        """After a rejected pick: the expression narrowed by what the rejection says was wanted ("no, the blue
        one"), and whether to ask before the next pick."""
        ask_next = self._strategy.asks_after_rejection
        correction = correction_text(reply)
        if not correction:
            return expr, ask_next
        tr = self.translate(correction)
        narrowed = conjoin(expr, tr.expression) if tr.ok and tr.expression is not None else None
        left = [c for c in (yield from self._candidates(narrowed)) if c not in rejected] if narrowed is not None else []
        if left:
            self.talk.shown |= set(named_classes(tr.expression, self.voc))
            return narrowed, ask_next
        # never act on a correction that fits nothing here: say so, and ask among what is left
        said = describe_expression(narrowed, self.voc) if narrowed is not None else None
        self._emit(EventKind.MESSAGE, f"I can't see {said} here." if said else (tr.error or "I did not get that."))
        return expr, True

    def _settle(self, open_classes: set[str], rejected: list[ObjectDesc]) -> None:
        """What the profile may count of the pick, and the outcome said (a pick said already is not said again)."""
        out, talk = self.outcome, self.talk
        if out.picked is not None:
            if rejected or (out.confirmations and out.status == Status.DONE):
                # the user accepted this pick, or rejected the others until it was left: a choice in every class
                # the words left open
                talk.shown |= open_classes
            talk.shown -= talk.left_open
            if out.announced is not None:
                out.announced = [c for c in out.announced if c not in talk.left_open]
            out.shown = [c for c in self.voc.class_names if c in talk.shown and out.picked.get(c) is not None]
        if out.announced is None or out.status != Status.DONE:
            self._emit(EventKind.OUTCOME, out.message)

    def _resolve(self, expr: Expr, cands: list[ObjectDesc], ask: bool) -> Choice:
        """Choose the target among the candidates (see :data:`robotask.core.strategies.Choice`)."""
        if len(set(cands)) == 1:
            return cands[0], None, expr
        chosen = None if ask else self._strategy.choose(self, expr, cands)
        return chosen if chosen is not None else self.ask(expr, cands)

    def profile_choice(self, expr: Expr, cands: list[ObjectDesc], confident_only: bool) -> Choice:
        """Choose by the profile, under the loop's rule (``confident_only``: ask where the rule is not confident)."""
        return self.rule.choose(self, expr, cands, confident_only)

    def ask(self, expr: Expr, cands: list[ObjectDesc]) -> Choice:
        """Ask until one candidate is left (:meth:`Dialogue.ask`)."""
        return self.talk.ask(expr, cands, self.profile)

    def ask_one(self, expr: Expr, cands: list[ObjectDesc], cls: str) -> tuple[Expr, list[ObjectDesc]] | None:
        """Ask about ``cls`` (:meth:`Dialogue.ask_one`)."""
        return self.talk.ask_one(expr, cands, cls)
