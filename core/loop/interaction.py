"""The one interaction loop: people (`say`, `chat`), evaluation and the public agent alike; only the User differs.

translate -> a request (verb, object, place, anchor) -> the objects the learned values say fit it -> resolve
(profile / question / the nearest) -> act (:class:`robotask.core.loop.acting.Actor`, one executor for every verb)
-> feedback and correction -> what the profile may count. The conversation itself is
:mod:`robotask.core.loop.dialogue`'s.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from typing import Any, ClassVar, cast

import numpy as np

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.dynamics import DIR_VEC, FIRST_OBJECT, Action
from robotask.core.errors import NoAnswer
from robotask.core.expr import Expr, canonical, conjoin
from robotask.core.kinds import ErrorKind, Event, EventKind, Outcome, Question, QuestionKind, Status
from robotask.core.language.model import Translation
from robotask.core.language.task import Place, Verb
from robotask.core.loop.acting import Act, Actor, Environment, Region, Room, RoomView, Step, both, full_expression
from robotask.core.loop.batching import ValueRequest, Values, drive
from robotask.core.loop.dialogue import Dialogue
from robotask.core.loop.doors import Doorway
from robotask.core.loop.phrasing import (
    correction_text,
    describe_expression,
    how_to_correct,
    is_rejection,
    named_classes,
    say_expression,
)
from robotask.core.loop.request import Part, Request, request_of
from robotask.core.loop.users import NoUser, ScriptedUser, SimulatedUser, User
from robotask.core.profile import Profile
from robotask.core.questions import differing_classes
from robotask.core.resolve import matches
from robotask.core.rules import Rule, ThesisRule, pick_reason
from robotask.core.strategies import Choice
from robotask.core.strategies import strategy as strategy_named

__all__ = [
    "Interaction",
    "ValueRequest",
    "drive",
    "stepping",
    "Event",
    "EventKind",
    "Outcome",
    "Question",
    "QuestionKind",
    "NoAnswer",
    "User",
    "NoUser",
    "ScriptedUser",
    "SimulatedUser",
    "correction_text",
    "describe_expression",
    "is_rejection",
    "pick_reason",
    "say_expression",
    "ErrorKind",
    "Status",
    "Request",
    "Part",
    "request_of",
]


def stepping(steps: Generator[Step, Any, Outcome], env: Any) -> Generator[ValueRequest, Any, Outcome]:
    """The loop's decisions with its actions taken in ``env``: a generator of value requests only (for
    :func:`drive`)."""
    answer: Any = None
    while True:
        try:
            request = steps.send(answer)
        except StopIteration as stop:
            return stop.value
        if isinstance(request, Act):
            env.step(request.action)
            answer = None
        else:
            answer = yield request


NEAR_ANCHOR = ("near", "taken")
"""The clearings (:meth:`Interaction._clearing`) that open the way to an anchor seen."""


@dataclass
class Interaction:
    """One request in one scene. ``env`` is a minigrid environment (robotask's room, or any of box / ball / key
    objects) already reset to the scene."""

    MAX_REGRASPS: ClassVar[int] = 3
    """Times a held object is put down to clear a way and picked up again, in one put next to."""

    env: Environment | None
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
    seen: RoomView | None = None
    """What the agent has seen of the room, where it acts from its observations (default: the whole grid of
    ``env``)."""
    places_from_start: bool = False
    """Places ("on your left") refer to the pose the agent had when the loop was made, for every request it carries
    out (BabyAI's meaning for the clauses of one mission), not to its pose when each request is given."""

    def __post_init__(self) -> None:
        self.voc: Vocabulary = self.values.voc
        self._strategy = strategy_named(self.strategy)
        self.budget: int = self.values.spec.budget if self.max_steps is None else self.max_steps
        if self.seen is None and self.env is None:
            raise ValueError("an interaction needs an environment, or what the agent has seen of one")
        self.room: RoomView = self.seen if self.seen is not None else Room(cast(Environment, self.env), self.voc)
        self.actor = Actor(self.room, self.values, self.budget, self._emit)
        self.doorway = Doorway(
            self.actor, self.room, self._fetch, lambda seen: self._clear_holding(None, seen), self._free_hands
        )
        self.outcome = Outcome("", None, [])
        self.talk = self._dialogue()
        self._answered_cells: Region | None = None
        self._put_down_at: dict[ObjectDesc, Region] = {}  # where _free_hands last put each down
        self._put_reason: str | None = None
        self._must_ask = False
        self.request: Request | None = None
        """The request being carried out (as read from the words, once)."""

    def _dialogue(self) -> Dialogue:
        return Dialogue(self.user, self.translate, self.voc, self.outcome, self._emit, self._in_place)

    def _emit(self, kind: EventKind, text: str, **data: Any) -> None:
        if self.on_event:
            self.on_event(Event(kind, text, data))

    # --- running ------------------------------------------------------------------------------------------------

    def run(
        self,
        instruction: str,
        expression: Expr | None = None,
        translation: Translation | None = None,
        request: Request | None = None,
    ) -> Outcome:
        """Carry out ``instruction`` (translated unless ``expression``, its ``translation`` or the ``request`` is
        given)."""
        return drive([self.steps(instruction, expression, translation, request)])[0]

    def steps(
        self,
        instruction: str,
        expression: Expr | None = None,
        translation: Translation | None = None,
        request: Request | None = None,
    ) -> Generator[ValueRequest, Any, Outcome]:
        """:meth:`run` as a generator that yields a :class:`ValueRequest` whenever it needs values, so that many
        interactions can share one forward pass (:func:`drive`); its actions are taken in ``env``."""
        return (yield from stepping(self.decisions(instruction, expression, translation, request), self.env))

    def decisions(
        self,
        instruction: str,
        expression: Expr | None = None,
        translation: Translation | None = None,
        request: Request | None = None,
    ) -> Generator[Step, Any, Outcome]:
        """The loop itself: yields value requests and the actions to take (:class:`Act`), returns the outcome."""
        out = self.outcome = Outcome(instruction, None, [])
        self.talk = self._dialogue()
        if not self.places_from_start:
            self.actor.start_here()
        self._answered_cells, self._put_reason, self._must_ask = None, None, False
        if request is None and expression is not None:
            request = Request(Verb.PICK_UP, Part(expression))
        if request is None:
            request = self._understood(translation or self.translate(instruction))
            if request is None:
                return out
        self.request = request
        out.verb = request.verb.value
        if request.door is not None:
            yield from self.doorway.carry_out(out, request.door)
        elif request.verb is Verb.DROP:
            yield from self._drop()
        elif self._refused(request):
            pass
        elif request.held or (yield from self._object(request)):
            if request.verb is Verb.PUT_NEXT_TO:
                yield from self._put(request)
        if not out.said_not_asked or out.status != Status.DONE:
            self._emit(EventKind.OUTCOME, out.message)
        return out

    def _understood(self, tr: Translation) -> Request | None:
        """The request of a translation (read back first where it asks to be); None: not one to act on (status
        set)."""
        out = self.outcome
        if not tr.ok and tr.without_anchor is not None and self.user_answers:
            tr = tr.without_anchor  # "put the ball next to it": asked next to which object
        tr = self.talk.confirmed(tr)
        request = request_of(tr, self.voc) if tr.ok else None
        if request is None:
            out.end(Status.NOT_UNDERSTOOD, tr.error or "that is not an object to pick up")
            out.translation_errors += 1
            self._emit(EventKind.OUTCOME, out.message)
        return request

    def _refused(self, request: Request) -> bool:
        """A request that names what cannot be done, said by name (status set)."""
        out = self.outcome
        if request.held and self.room.carrying() is None:
            out.end(
                Status.NOTHING_CARRIED,
                'I am not carrying anything: say what to put there, e.g. "put the ball next to the box".',
            )
            return True
        if (
            request.obj is not None
            and request.anchor is not None
            and request.obj.place is None
            and request.anchor.place is None
            and request.obj.expr == request.anchor.expr
        ):
            out.end(
                Status.SAME_OBJECT,
                f"I can't put {describe_expression(request.obj.expr, self.voc)} next to "
                "itself: name another object to put it next to.",
            )
            return True
        return False

    # --- the object -----------------------------------------------------------------------------------------------

    def _object(self, request: Request) -> Generator[Step, Any, bool]:
        """Resolve and reach the object of ``request`` (picked up, or faced for go to); whether that was done."""
        out, part = self.outcome, request.obj
        assert part is not None
        finish = Verb.GO_TO if request.verb is Verb.GO_TO else Verb.PICK_UP
        if finish is Verb.PICK_UP:
            yield from self._free_hands()
        expr = canonical(part.expr, self.voc)
        self.talk.shown = set(named_classes(expr, self.voc))
        region = self.actor.region(part.place, expr, part.anchor)
        nearest = part.place is Place.NEAREST or part.any_will_do
        if nearest:
            self.talk.left_open = set(self.voc.class_names)  # "the nearest", "any": a pick by place, not by taste
        cands = yield from self._explored(expr, region, hands_free=True)
        if finish is Verb.PICK_UP and cands:  # a key fetched for a door on the way: the door opened, the key put down
            yield from self.doorway.use_key(self.outcome)
            yield from self._free_hands()
        out.candidates, out.expression = cands, str(expr)
        if not cands:
            found = yield from self._elsewhere(expr, part, region)
            if found is None:
                return False
            expr, cands, region = found
            out.candidates = cands
        if nearest:
            cands = cands[:1]  # nearest first
        self._emit(
            EventKind.CANDIDATES, f"{len(cands)} candidate(s): " + ", ".join(c.words() for c in cands), candidates=cands
        )
        open_classes = set(differing_classes(cands, self.voc)) if cands else set()  # what the words left open
        rejected = yield from self._pursue(expr, open_classes, region, finish, request.verb, nearest)
        self._settle(open_classes, rejected)
        return out.status == Status.DONE and out.picked is not None

    def _explored(
        self, expr: Expr, region: Region | None, hands_free: bool = False
    ) -> Generator[Step, Any, list[ObjectDesc]]:
        """The candidates, where the agent sees only part of the room looking further until it sees one it can
        reach, or there is nothing left to see (the learned values say where to look: :meth:`Actor.look`).
        ``hands_free``: what the agent holds is not needed (a key fetched for a door): where an object in the way
        could be moved but for it, it is put down first."""
        tried: dict[tuple[bytes, bytes], set[int]] = {}
        partial = self.room.frontier() is not None
        freed, regrasps = False, 0
        while True:
            if partial and not self.actor.glimpses(expr, region):  # nothing like it seen yet: look further
                if (yield from self.actor.explore(self.outcome, tried)) or (
                    yield from self.doorway.unlock_any(self.outcome)
                ):
                    continue
                if (
                    not hands_free
                    and regrasps < self.MAX_REGRASPS
                    and (yield from self._clear_holding(None, lambda: self.actor.glimpses(expr, region)))
                ):
                    regrasps += 1  # holding what is needed: put down while the way is cleared
                    continue
            cands = yield from self.actor.candidates(expr, self.budget - self.outcome.steps, region)
            if cands or not partial or self.actor.can_clear(expr, region):
                return cands  # reachable, or the way is blocked by an object that can be moved
            if not hands_free and self.room.carrying() is not None and self._clearing((expr, region)) in NEAR_ANCHOR:
                return cands  # an anchor seen, cut off by objects that can be moved once what is held is put down
            if not (yield from self.actor.explore(self.outcome, tried)) and not (
                yield from self.doorway.unlock_any(self.outcome)
            ):  # seen, but the way there is not: look on, or open a locked door with its key
                if hands_free and not freed and self.room.carrying() is not None:
                    freed = True  # an object in the way may be moved once the hands are free
                    yield from self._free_hands()
                    continue
                return cands

    def _elsewhere(
        self, expr: Expr, part: Part, region: Region | None
    ) -> Generator[Step, Any, tuple[Expr, list[ObjectDesc], Region | None] | None]:
        """Nothing the words fit can be reached in the place they say: what to act on instead (the person asked
        about what there is elsewhere, or, where a way is blocked, the words as they are), or None (status set)."""
        out = self.outcome
        what = describe_expression(expr, self.voc)
        where = _place_words(part, self.voc)
        if self.actor.sees(expr, region):
            return expr, [], region  # seen in the place, but the way is blocked: the actor may clear it
        if region is not None:
            elsewhere = yield from self.actor.candidates(expr, self.budget - out.steps)
            if elsewhere and self.user_answers:
                lead = f"I can't see {what}{where}."
                if len(set(elsewhere)) > 1:
                    self.talk.lead, self._must_ask = lead, True
                    return expr, elsewhere, None
                if self.talk.yes(f"{lead} Do you mean the {elsewhere[0].words()}? (yes, or no)", elsewhere[0]):
                    return expr, elsewhere, None
                out.end(Status.NONE_WANTED, "Then tell me what you would like instead.")
                return None
            if elsewhere or self.actor.sees(expr):
                out.end(
                    Status.NOTHING_IN_PLACE,
                    f"I can't see {what}{where}, but there is one elsewhere: which one "
                    f'do you mean ("the nearest {what.split(" ", 1)[1]}", say)?',
                )
                return None
        out.end(
            Status.NOTHING_MATCHES, f"I can't see {what}{where} here." if not where else f"I can't see {what}{where}."
        )
        return None

    @property
    def user_answers(self) -> bool:
        """Whether there is someone to ask (the public agent has nobody)."""
        return not isinstance(self.user, NoUser)

    def _pursue(
        self,
        expr: Expr,
        open_classes: set[str],
        region: Region | None,
        finish: Verb,
        verb: Verb,
        nearest: bool = False,
    ) -> Generator[Step, Any, list[ObjectDesc]]:
        """Choose, reach, and take the user's correction, until a pick stands or the steps run out (status set);
        returns the picks the user turned down. ``nearest``: the words say which ("the nearest", "any")."""
        out = self.outcome
        rejected: list[ObjectDesc] = []
        ask_next = self._strategy.asks_first or self._must_ask
        blocked = not out.candidates
        while out.steps < self.budget:
            if blocked or not self.user_answers:
                cands = list(out.candidates)
                target, reason, aim, goal = None, None, expr, None  # any of them: the values take the nearest
            else:
                cands = [
                    c
                    for c in (yield from self.actor.candidates(expr, self.budget - out.steps, region))
                    if c not in rejected
                ]
                if not cands:
                    out.end(Status.GAVE_UP, "nothing else here fits what you asked for.")
                    return rejected
                if nearest:
                    cands = cands[:1]  # best value first
                target, reason, expr = self._resolve(expr, cands, ask_next)
                if target is None:
                    return rejected  # no answer / gave up, status already set
                acted = expr if reason is None else conjoin(expr, full_expression(target, self.voc))
                out.expression = str(canonical(acted, self.voc))
                aim = full_expression(target, self.voc)
                goal = self.voc.goal_index[target] if region is None and self._answered_cells is None else None
            where = both(region, self._answered_cells)
            reached = yield from self.actor.reach(out, finish, aim, goal, where)
            got = self.room.carrying() if finish is Verb.PICK_UP else (self.actor.faced() if reached else None)
            if out.first_pick is None:
                out.first_pick = got
            if not reached:
                self._not_reached(expr, target)
                return rejected
            if got is None or (got != target if target is not None else not matches(expr, got, self.voc)):
                if finish is Verb.GO_TO:  # facing something the words do not fit: never said to be done
                    out.end(Status.OUT_OF_STEPS, "I lost my way and stopped.")
                    return rejected
                # the agent holds something it did not aim for (what it holds is part of its observation, the goal
                # buffer): put it back and try again
                assert got is not None  # a pickup reached holds something
                out.wrong_pickups += 1
                said = target.words() if target is not None else describe_expression(expr, self.voc).split(" ", 1)[1]
                if not (
                    yield from self.actor.drop(out, f"That is the {got.words()}, not the {said}: I put it down again.")
                ):
                    out.end(Status.OUT_OF_STEPS, f"I picked up the {got.words()} by mistake and ran out of steps.")
                    return rejected
                continue
            confirm = self.rule.thesis_protocol if self.confirm_picks is None else self.confirm_picks
            done = _done_words(finish, got)
            reply = ""
            if reason is not None and verb is not Verb.PUT_NEXT_TO:  # a put next to is said once it is done
                reply = self.talk.pick_reply(got, reason, cands, confirm, open_classes, done)
            else:
                self._put_reason = reason
            if reason is None or not is_rejection(reply):
                out.picked = got
                out.end(Status.DONE, f"{done}.")
                return rejected
            out.answers.append(reply)
            out.wrong_pickups += 1
            out.announced = None  # turned down: what it left open is not accepted
            rejected.append(got)
            if finish is Verb.PICK_UP and not (
                yield from self.actor.drop(out, f"Sorry. I put the {got.words()} down again.")
            ):
                out.end(Status.OUT_OF_STEPS, f"I ran out of steps holding the {got.words()}.")
                return rejected
            expr, ask_next = yield from self._corrected(expr, reply, rejected, region)
        out.end(Status.OUT_OF_STEPS, "I ran out of steps.")
        return rejected

    def _not_reached(self, expr: Expr, target: ObjectDesc | None) -> None:
        """Why the object was not reached (status set)."""
        out = self.outcome
        if out.steps >= self.budget:
            said = target.words() if target is not None else describe_expression(expr, self.voc).split(" ", 1)[1]
            out.end(Status.OUT_OF_STEPS, f"I ran out of steps before reaching the {said}.")
        else:
            out.end(Status.UNREACHABLE, f"I can see {describe_expression(expr, self.voc)} but cannot reach it.")

    def _corrected(
        self, expr: Expr, reply: str, rejected: list[ObjectDesc], region: Region | None
    ) -> Generator[Step, Any, tuple[Expr, bool]]:
        """After a rejected pick: the expression narrowed by what the rejection says was wanted ("no, the blue
        one"), and whether to ask before the next pick."""
        ask_next = self._strategy.asks_after_rejection
        correction = correction_text(reply)
        if not correction:
            return expr, ask_next
        tr = self.translate(correction)
        narrowed = conjoin(expr, tr.expression) if tr.ok and tr.expression is not None else None
        left = (
            [
                c
                for c in (yield from self.actor.candidates(narrowed, self.budget - self.outcome.steps, region))
                if c not in rejected
            ]
            if narrowed is not None
            else []
        )
        if left and narrowed is not None and tr.expression is not None:
            self.talk.shown |= set(named_classes(tr.expression, self.voc))
            return narrowed, ask_next
        # never act on a correction that fits nothing here: say so, and ask among what is left
        said = describe_expression(narrowed, self.voc) if narrowed is not None else None
        self._emit(EventKind.MESSAGE, f"I can't see {said} here." if said else (tr.error or "I did not get that."))
        return expr, True

    def _settle(self, open_classes: set[str], rejected: list[ObjectDesc]) -> None:
        """What the profile may count of the pick."""
        out, talk = self.outcome, self.talk
        if out.picked is None:
            return
        if rejected or (out.confirmations and out.status == Status.DONE):
            # the user accepted this pick, or rejected the others until it was left: a choice in every class
            # the words left open
            talk.shown |= open_classes
        talk.shown -= talk.left_open
        if out.announced is not None:
            out.announced = [c for c in out.announced if c not in talk.left_open]
        out.shown = [c for c in self.voc.class_names if c in talk.shown and out.picked.get(c) is not None]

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

    def _in_place(self, expr: Expr, cands: list[ObjectDesc], tr: Translation) -> list[ObjectDesc] | None:
        """The candidates an answer by place picks ("the left one", "the red one at the top", "the one nearest
        you"), where the learned values find their objects; None when the answer names no place. The cells it
        picks are kept, so that of two identical objects the one the answer points at is the one acted on."""
        task = tr.task
        if not tr.ok or task is None or task.place is None or task.verb is not Verb.PICK_UP:
            return None
        fits = [c for c in cands if tr.expression is None or matches(tr.expression, c, self.voc)]
        if task.place is Place.NEAREST:
            return fits[:1]  # the candidates come nearest first
        narrowed = conjoin(expr, tr.expression) if tr.expression is not None else expr
        region = self.actor.region(task.place, narrowed, tr.anchor)
        assert region is not None
        cells = region(self.room.codes())
        picked = [c for c in fits if (self.actor.cells_of(c) & cells).any()]
        if picked:
            self._answered_cells = self.actor.pinned(cells)
        return picked

    def _fetch(self, desc: ObjectDesc) -> Generator[Step, Any, bool]:
        """Pick up an object like ``desc`` (a key for a locked door), as any pickup is carried out."""
        return (yield from self._object(Request(Verb.PICK_UP, Part(full_expression(desc, self.voc)))))

    # --- holding, dropping, putting -------------------------------------------------------------------------------

    def _free_hands(self, avoid: Region | None = None) -> Generator[Step, Any, None]:
        """Before a pickup: put down what the robot holds, in the free cell around it the fewest turns away that
        closes no doorway and cuts nothing off (its map says which); where none will do, in the nearest cell that
        will, or else in any free cell around (one step on first, between two doors). ``avoid``: cells not to put
        it in (next to an anchor it was taken away from)."""
        out = self.outcome
        held = self.room.carrying()
        if held is None:
            return
        if self.actor.in_doorway() and self.actor.free_ahead():
            yield from self.actor.take(out, int(Action.FORWARD))  # off the door first

        def cells(codes: np.ndarray) -> np.ndarray:
            return self.actor.droppable(codes) & (True if avoid is None else ~avoid(codes))

        turns = self.actor.turns_to_drop(True, avoid)
        if turns is None and (
            yield from self.actor.reach(out, Verb.GO_TO, self.actor.marker(), None, None, marks=cells)
        ):  # nowhere around: to the nearest cell that will do
            turns = self.actor.turns_to_drop(True, avoid)
        if turns is None:
            turns = self.actor.turns_to_drop(False)
        if turns is None and self.actor.can_step() and out.steps < self.budget:
            yield from self.actor.take(out, int(Action.FORWARD))  # nowhere here (between two doors): one step on
            turns = self.actor.turns_to_drop(False)
        if turns is None:
            return
        for action in turns:
            if out.steps >= self.budget:
                return
            yield from self.actor.take(out, action)
        if (yield from self.actor.drop(out, f"I put the {held.words()} down first.")) and self.room.carrying() is None:
            self._put_down_at[held] = self.actor.object_ahead()

    def _pick_up_again(self, held: ObjectDesc) -> Generator[Step, Any, bool]:
        """Pick up again the object ``held`` was (where it was put down last: another object like it is not it, as
        BabyAI follows objects). Whether it holds it."""
        where = self._put_down_at.get(held)
        picked = yield from self.actor.reach(self.outcome, Verb.PICK_UP, self.actor.goal_expression(held), None, where)
        return bool(picked) and self.room.carrying() == held

    def _drop(self) -> Generator[Step, Any, None]:
        """Put down what the robot holds."""
        out = self.outcome
        held = self.room.carrying()
        if held is None:
            out.end(Status.NOTHING_CARRIED, "I am not carrying anything.")
            return
        yield from self.actor.take(out, int(Action.DROP))
        if self.room.carrying() is not None:
            out.end(Status.UNREACHABLE, "I can't put it down here: the cell in front of me is not free.")
        else:
            out.end(Status.DONE, f"I put the {held.words()} down.")

    def _put(self, request: Request) -> Generator[Step, Any, None]:
        """Holding the object: choose the anchor (asking where the words leave it open, as for the object) and put
        the object down next to it."""
        out = self.outcome
        held = self.room.carrying()
        assert held is not None
        if request.held:
            out.held = held  # chosen at an earlier turn: not a pick of this one
        if request.anchor_door is not None:

            def put_down(aim: None, where: Region) -> Generator[Step, Any, bool]:
                return (yield from self._holding_again(held)) and (yield from self._put_down(aim, where))

            yield from self.doorway.put_next_to(out, request.anchor_door, held, put_down)
            return
        part = request.anchor if request.anchor is not None else self._anchor_named()
        if part is None:
            return
        object_talk = self.talk
        self.talk = anchor_talk = self._dialogue()
        anchor_talk.anchor_of, self._answered_cells = held.words(), None
        try:
            chosen = yield from self._anchor(part)
        finally:
            self.talk = object_talk
        if chosen is None:
            return
        target, reason, expr, cands, region = chosen
        if not (yield from self._holding_again(held)):
            return
        aim = expr if target is None else full_expression(target, self.voc)
        where = both(region, self._answered_cells)
        if not (yield from self._put_down(aim, where)):
            said = describe_expression(expr, self.voc)
            out.end(
                Status.OUT_OF_STEPS if out.steps >= self.budget else Status.UNREACHABLE,
                "I ran out of steps." if out.steps >= self.budget else f"I can't reach a free cell next to {said}.",
            )
            return
        anchor = target or self._anchor_beside(expr)
        out.anchor = anchor
        done = f"I put the {held.words()} next to the {anchor.words()}" if anchor else f"I put the {held.words()} down"
        if target is not None:
            anchor_talk.shown -= anchor_talk.left_open
            out.anchor_shown = [c for c in self.voc.class_names if c in anchor_talk.shown and target.get(c) is not None]
        if self.user_answers and (reason is not None or self._put_reason is not None):
            self._say_put(done, held, anchor, reason, cands, object_talk, anchor_talk)
        out.end(Status.DONE, f"{done}.")

    def _holding_again(self, held: ObjectDesc) -> Generator[Step, Any, bool]:
        """After looking for an anchor: where ``held`` was put down on the way (a key fetched for a locked door),
        open that door with the key, put the key down and pick ``held`` up again (status set where it cannot)."""
        if self.room.carrying() == held:
            return True
        yield from self.doorway.use_key(self.outcome)
        yield from self._free_hands()
        if self.room.carrying() is None and (yield from self._pick_up_again(held)):
            return True
        self.outcome.end(
            Status.OUT_OF_STEPS if self.outcome.steps >= self.budget else Status.UNREACHABLE,
            f"I put the {held.words()} down to open a door and could not pick it up again.",
        )
        return False

    def _put_down(self, aim: Expr | None, where: Region | None) -> Generator[Step, Any, bool]:
        """Drop what is held in a free cell next to the anchor (what ``aim`` fits in ``where``; no ``aim``: the cells
        ``where`` admits); where none can be reached in what the agent has seen, it looks further and tries again."""
        tried: dict[tuple[bytes, bytes], set[int]] = {}
        clearings = 0
        near = self.actor.anchor_cells((aim, where))
        while True:
            marker = self.actor.marker()
            if (yield from self.actor.reach(self.outcome, Verb.PUT_NEXT_TO, marker, None, None, anchor=(aim, where))):
                return True
            if (yield from self.actor.look(self.outcome, tried)):
                continue
            if clearings >= self.MAX_REGRASPS or not (
                yield from self._clear_holding((aim, where), lambda: self.actor.can_face(near))
            ):
                return False
            clearings += 1

    def _clearing(self, anchor: tuple[Expr | None, Region | None] | None) -> str | None:
        """What putting the held object down would let the agent clear (:meth:`_clear_holding`): "near" (the way
        to the free cells next to the anchor), "taken" (a cell next to it, from another object), "look" (the way to
        the places to look from, where no anchor is seen), or None (nothing that helps)."""
        codes = self.room.codes()
        if anchor is not None:
            near = self.actor.anchor_cells(anchor)
            if near(codes).any() and self.actor.opens_if_cleared(near):
                return "near"
            taken = self.actor.anchor_cells(anchor, taken=True)
            if taken(codes).any() and (self.actor.can_face(taken) or self.actor.opens_if_cleared(taken)):
                return "taken"  # no free cell next to it to be reached: one taken by another object, freed
        frontier = self.room.frontier()  # no anchor seen that this helps: the places to look from, cut off
        return "look" if frontier is not None and self.actor.opens_if_cleared(lambda _: frontier) else None

    def _clear_holding(
        self, anchor: tuple[Expr | None, Region | None] | None, seen: Callable[[], bool]
    ) -> Generator[Step, Any, bool]:
        """Holding an object, the way is cut off by others: every free cell next to the anchor, or every place to
        look from where no anchor (or none) is seen; or other objects stand in every cell next to the anchor. Put
        what is held down, clear the way (the objects in it fetched and put aside) or move one of those objects
        away, and pick up what was held again. Whether it holds it again."""
        out = self.outcome
        held = self.room.carrying()
        mode = self._clearing(anchor)
        if held is None or mode is None:
            return False
        near = self.actor.anchor_cells(anchor) if anchor is not None else None
        taken = self.actor.anchor_cells(anchor, taken=True) if anchor is not None else None
        yield from self._free_hands()
        if self.room.carrying() is not None:
            return False
        if mode == "near":
            assert near is not None
            yield from self.actor.reach(out, Verb.GO_TO, self.actor.marker(), None, None, marks=near)
        elif mode == "look":  # looking on until what was looked for is seen (``seen``), or nothing is left to see
            looked: dict[tuple[bytes, bytes], set[int]] = {}
            while not seen() and (yield from self.actor.explore(out, looked)):
                pass
        elif (
            taken is not None
            and near is not None
            and (yield from self.actor.reach(out, Verb.GO_TO, self.actor.marker(), None, None, marks=taken))
        ):
            yield from self.actor.take(out, int(Action.PICKUP))  # one of them, put down away from the anchor
            if self.room.carrying() is not None and out.steps < self.budget - 2:
                for _ in range(2):
                    yield from self.actor.take(out, int(Action.LEFT))
                yield from self._free_hands(avoid=lambda codes: taken(codes) | near(codes))
        if self.room.carrying() is not None:
            return False
        return (yield from self._pick_up_again(held))

    def _say_put(
        self,
        done: str,
        held: ObjectDesc,
        anchor: ObjectDesc | None,
        anchor_reason: str | None,
        cands: list[ObjectDesc],
        object_talk: Dialogue,
        anchor_talk: Dialogue,
    ) -> None:
        """A put next to whose object or anchor the words left open: said once it is done, with the way to change
        it (the next turn may correct it); what it left open counts once the person goes on."""
        out = self.outcome
        reasons, fix = [], ""
        if self._put_reason is not None:
            out.announced = [
                c
                for c in differing_classes(out.candidates, self.voc)
                if c not in object_talk.shown and c not in object_talk.left_open
            ]
            reasons.append(self._put_reason)
            fix = how_to_correct(held, out.candidates, self.voc)
        if anchor_reason is not None and anchor is not None:
            out.anchor_announced = [
                c
                for c in differing_classes(cands, self.voc)
                if c not in anchor_talk.shown and c not in anchor_talk.left_open
            ]
            reasons.append(anchor_reason)
            fix = how_to_correct(anchor, cands, self.voc)
        self.user.answer(
            Question(f"{done}{''.join(dict.fromkeys(reasons))}. {fix}", QuestionKind.PICK, pick=anchor or held)
        )

    def _anchor_named(self) -> Part | None:
        """ "Put it next to it": the anchor the person names when asked (None: no usable answer, status set)."""
        tr = self.talk.anchor_named()
        request = request_of(tr, self.voc) if tr is not None else None
        return None if request is None or request.obj is None else request.obj

    def _anchor(self, part: Part) -> Generator[Step, Any, tuple | None]:
        """The anchor chosen among what its words fit: (target or None for any, reason, expression, candidates,
        region), or None (status set)."""
        out = self.outcome
        expr = canonical(part.expr, self.voc)
        self.talk.shown = set(named_classes(expr, self.voc))
        region = self.actor.region(part.place, expr)
        cands = yield from self._explored(expr, region)
        if not cands:
            found = yield from self._elsewhere(expr, part, region)
            if found is None:
                return None
            expr, cands, region = found
        if part.place is Place.NEAREST or part.any_will_do:
            self.talk.left_open = set(self.voc.class_names)
            cands = cands[:1]
        out.anchor_candidates = cands
        if not cands or not self.user_answers:
            return None, None, expr, cands, region
        target, reason, expr = self._resolve(expr, cands, self._strategy.asks_first or self._must_ask)
        if target is None:
            return None
        return target, reason, expr, cands, region

    def _anchor_beside(self, expr: Expr) -> ObjectDesc | None:
        """The object the words of the anchor fit in a cell next to the one just put down (facing it)."""
        fx, fy = self.actor.front()
        codes = self.room.codes()
        cells = self.values.matching_cells(codes, expr)
        for dx, dy in DIR_VEC:
            cx, cy = fx + dx, fy + dy
            if (
                0 <= cx < codes.shape[0]
                and 0 <= cy < codes.shape[1]
                and cells[cx, cy]
                and codes[cx, cy] >= FIRST_OBJECT
            ):
                return self.voc.goals[int(codes[cx, cy]) - FIRST_OBJECT]
        return None


def _done_words(finish: Verb, got: ObjectDesc) -> str:
    return f"I went to the {got.words()}" if finish is Verb.GO_TO else f"I picked up the {got.words()}"


def _place_words(part: Part, voc: Vocabulary) -> str:
    """The place of a part as said after its object (" on your left", " next to a box"), "" for none."""
    place = part.place
    if place is None or place is Place.NEAREST:
        return ""
    if place is Place.NEXT_TO:
        return f" next to {describe_expression(part.anchor, voc)}" if part.anchor is not None else " next to it"
    return f" {place.value}"
