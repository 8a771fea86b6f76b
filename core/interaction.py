"""The interaction loop that serves people (`say`, `chat`) and evaluation alike; only the User differs.

translate -> compose the learned values -> satisfiable goals -> resolve (profile / question / random) -> act ->
feedback and correction -> profile update.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Protocol

import numpy as np
import torch

from robotask.core.errors import RobotaskError
from robotask.core.kinds import QuestionKind, Status
from robotask.core.attributes import ObjectDesc, Vocabulary, vocabulary
from robotask.core.expr import Expr, Or, Token, conjoin, canonical
from robotask.core.dynamics import ACTION_WORDS, DROP, PICKUP, Action
from robotask.core.strategies import strategy as strategy_named
from robotask.core.resolve import best_class, differing_classes, matches, options, profile_choice
from robotask.core.values import ValueFunctions, expression_tasks, untried_best
from robotask.profiles.model import Profile
from robotask.profiles.rules import RiskRule

MAX_ASKS = 3
MAX_EMPTY = 5
"""Empty answers to one question that are asked again before they count as tries."""


class Question(str):
    """Text put to the user; ``kind`` (a :class:`QuestionKind`) says what it asks of the user."""

    kind: str = QuestionKind.CLARIFY

    def __new__(cls, text: str, kind: str = QuestionKind.CLARIFY, options: list[str] | None = None) -> Question:
        obj = super().__new__(cls, text)
        obj.kind = kind
        obj.options = options or []
        return obj


class User(Protocol):
    def answer(self, question: Question) -> str: ...


class NoAnswer(RobotaskError):
    """A question needed an answer and none was available."""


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


from robotask.core.language.vocabulary import NO, REJECTIONS, YES, example_for  # noqa: E402


@dataclass
class _Refused:
    """A translation the user turned down or that stayed unsure."""

    text: str
    error: str
    expression: Expr | None = None
    ok: bool = False
    no_preference: bool = False
    confirm: bool = False


class SimulatedUser:
    """Knows the object it wants and answers truthfully (evaluation); ``phrase`` words its answers."""

    def __init__(self, wanted: ObjectDesc, voc: Vocabulary, phrase: Callable[[str], str] | None = None) -> None:
        self.wanted, self.voc = wanted, voc
        self.phrase = phrase or (lambda value: value)
        self.last_pick: ObjectDesc | None = None

    def answer(self, question: Question) -> str:
        if question.kind in (QuestionKind.CONFIRM, QuestionKind.PICK):  # a pick said or read back: turned down when it is not the one
            return "" if self.last_pick == self.wanted else "no"
        if question.kind == QuestionKind.CONFIRM_READING:
            reading = getattr(question, "reading", None)
            return "yes" if reading is None or matches(reading, self.wanted, self.voc) else "no"
        for cls in self.voc.classes:
            if question.options and all(o in cls.values for o in question.options):
                return self.phrase(self.wanted.get(cls.name))
        return "either"


@dataclass
class ValueRequest:
    """What an interaction needs next: the base-task values of one observation, the RGB frame of the layout
    ``codes`` (side, side) with the agent at ``pose`` (1, 3), which :func:`drive` renders."""

    values: object
    codes: np.ndarray
    pose: np.ndarray
    goal: int | None = None
    """When set, the answer is the action values (action,) towards this goal index: the conjunction of the goal's
    full description, computed from the values of that goal alone."""
    tasks: tuple[int, ...] | None = None
    """Otherwise the answer is the values (task, goal, action) of these base tasks (token indices; None: all)."""
    expr: Expr | None = None
    """With ``tasks`` (those ``expr`` reads): the answer is (the composed values (goal, action), the satisfiable
    goals (goal,) with ``steps`` left)."""
    steps: int = 0


def drive(loops: list[Generator[ValueRequest, torch.Tensor, object]]) -> list:
    """Run generators that yield :class:`ValueRequest` until they return; returns their results in order.

    Each round answers the requests of all unfinished generators with one batched forward pass per value-function
    object and kind of request, so many episodes cost about as many forward passes as the longest of them. The
    order of requests in a batch is the order of ``loops``, so a run is deterministic."""
    results: list = [None] * len(loops)
    pending: dict[int, ValueRequest] = {}

    def advance(i: int, answer: torch.Tensor | None) -> None:
        try:
            pending[i] = loops[i].send(answer)  # type: ignore[arg-type]
        except StopIteration as stop:
            results[i] = stop.value

    for i in range(len(loops)):
        advance(i, None)
    while pending:
        groups: dict[tuple, list[int]] = {}
        for i, request in pending.items():
            # requests batch together when their answers have the same shape
            shape = "act" if request.goal is not None else (None if request.tasks is None else len(request.tasks))
            if request.expr is not None:
                shape = ("candidates", shape)
            groups.setdefault((id(request.values), shape), []).append(i)
        answers: dict[int, torch.Tensor] = {}
        for (_, shape), group in groups.items():
            requests = [pending[i] for i in group]
            if shape == "act":  # the decisions of acting interactions, each for its own goal only
                goals = np.array([[r.goal] for r in requests])
                tasks = np.array([_goal_tasks(r.values.voc)[r.goal] for r in requests])  # type: ignore[attr-defined]
                q = _evaluate(requests, goals, tasks)[:, :, 0, :]  # (B, T', A): the goal's own tasks
                answer = q.min(dim=1).values
            elif isinstance(shape, tuple):  # candidates: composed values and satisfiable goals
                answer = requests[0].values.candidates(  # type: ignore[attr-defined]
                    np.stack([r.codes for r in requests]), np.concatenate([r.pose for r in requests]),
                    [r.expr for r in requests], [r.steps for r in requests])
            else:
                answer = _evaluate(requests, None, None if shape is None else np.array([r.tasks for r in requests]))
            answers.update({i: answer[k] for k, i in enumerate(group)})
        pending = {}
        for i in sorted(answers):
            advance(i, answers[i])
    return results


def _evaluate(requests: list[ValueRequest], goals: np.ndarray | None, tasks: np.ndarray | None) -> torch.Tensor:
    """One forward pass over the layouts and poses of requests that share a values object."""
    pose = np.concatenate([r.pose for r in requests])
    codes = np.stack([r.codes for r in requests])
    values = requests[0].values
    options = {k: x for k, x in (("goals", goals), ("tasks", tasks)) if x is not None}
    return values.evaluate_layouts(codes, pose[:, :2], pose[:, 2], **options)  # type: ignore[attr-defined]


@lru_cache(maxsize=None)
def _goal_tasks_of(world: str) -> tuple[tuple[int, ...], ...]:
    membership = np.asarray(vocabulary(world).membership(), dtype=bool)  # (task, goal)
    return tuple(tuple(np.flatnonzero(column).tolist()) for column in membership.T)


def _goal_tasks(voc: Vocabulary) -> tuple[tuple[int, ...], ...]:
    """Per goal index, the base tasks that contain it (one per attribute class: its full description)."""
    return _goal_tasks_of(voc.world)


@dataclass
class Event:
    kind: str  # 'candidates', 'question', 'answer', 'choice', 'step', 'pickup', 'drop', 'outcome', 'message'
    text: str
    data: dict = field(default_factory=dict)


WAY_OUT = ' (or say "neither")'
"""Said after a question that a try did not answer: how to stop without choosing."""


@dataclass
class Outcome:
    instruction: str
    expression: str | None
    candidates: list[ObjectDesc]
    questions: list[str] = field(default_factory=list)
    answers: list[str] = field(default_factory=list)
    picked: ObjectDesc | None = None
    steps: int = 0
    wrong_pickups: int = 0
    translation_errors: int = 0
    status: str = Status.DONE  # done, nothing-matches, no-answer, gave-up, out-of-steps, not-understood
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

    def counted(self) -> list[str]:
        """The classes a profile counts once the person goes on: what they named, answered or confirmed, and what a
        pick said rather than asked about left open (not corrected, so accepted)."""
        return [*self.shown, *(c for c in (self.announced or []) if c not in self.shown)]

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
        }


@dataclass
class Interaction:
    """One instruction in one scene. ``env`` is a PickupEnv already reset to the scene."""

    env: object
    values: ValueFunctions
    translate: Callable[[str], object]
    user: User
    profile: Profile
    strategy: str = "up+q"
    rng: random.Random = field(default_factory=random.Random)
    on_event: Callable[[Event], None] | None = None
    max_steps: int | None = None
    """The step budget (default: the world's, 20 in the 5x5 room)."""
    rule: str = "thesis"
    """When the profile picks without asking: 'thesis' (the threshold rule on f/N) or 'risk' (:class:`RiskRule`)."""
    risk: float = 0.05
    """The risk rule's bound on the probability of a wrong pick."""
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
        if self.max_steps is None:
            self.max_steps = self.values.spec.budget
        self.outcome: Outcome | None = None
        self._cache_key: tuple[bytes, bytes] | None = None
        self._cache: dict[tuple[str, int], tuple] = {}  # candidates of the state _cache_key, by expression and steps

    # --- values from the current observation -------------------------------------------------------------

    def _state(self) -> tuple[np.ndarray, np.ndarray, tuple[bytes, bytes]]:
        """The current layout, the agent's pose (1, 3) and a key naming the state."""
        codes = self.env.codes()  # type: ignore[attr-defined]
        pose = np.array([[*self.env.agent_pos, self.env.agent_dir]])  # type: ignore[attr-defined]
        return codes, pose, (codes.tobytes(), pose.tobytes())

    def _candidates(self, expr: Expr) -> Generator[ValueRequest, object, list[ObjectDesc]]:
        """The goals the learned values say match ``expr`` and can be reached with the steps left, best value
        first (one request per distinct state, expression and steps left; see :func:`drive`)."""
        codes, pose, key = self._state()
        out = self.outcome
        left = self.max_steps - (out.steps if out is not None else 0)  # type: ignore[operator]
        if key != self._cache_key:
            self._cache_key, self._cache = key, {}
        ask = (str(expr), left)
        if ask not in self._cache:
            self._cache[ask] = yield ValueRequest(self.values, codes, pose, tasks=expression_tasks(expr, self.voc),
                                                  expr=expr, steps=left)
        q, mask = self._cache[ask]  # type: ignore[misc]
        order = q.max(dim=-1).values.argsort(descending=True).tolist()
        return [self.voc.goals[g] for g in order if mask[g]]

    def _emit(self, kind: str, text: str, **data) -> None:
        if self.on_event:
            self.on_event(Event(kind, text, data))

    # --- the loop ------------------------------------------------------------------------------------------

    def run(self, instruction: str, expression: Expr | None = None, translation=None) -> Outcome:
        """Carry out ``instruction`` (translated unless ``expression`` or its ``translation`` is given)."""
        return drive([self.steps(instruction, expression, translation)])[0]

    def steps(self, instruction: str, expression: Expr | None = None, translation=None) -> Generator[ValueRequest, torch.Tensor, Outcome]:
        """:meth:`run` as a generator that yields a :class:`ValueRequest` whenever it needs values, so that many
        interactions can share one forward pass (:func:`drive`)."""
        out = self.outcome = Outcome(instruction, None, [])
        if expression is None:
            tr = self._confirmed(translation or self.translate(instruction))
            if tr.ok and tr.no_preference:  # "anything": any object will do
                tr.expression = Or(tuple(Token(t) for t, c in self.voc.token_class.items() if c == "type"))
            if tr.ok and getattr(tr, "task", None) is not None:
                out.status = Status.NOT_UNDERSTOOD
                out.message = f"'{tr.task.describe()}' needs the agent (robotask.core.agent): this loop picks things up"
                self._emit("outcome", out.message)
                return out
            if not tr.ok or tr.expression is None:
                out.status, out.message = Status.NOT_UNDERSTOOD, tr.error or "that is not an object to pick up"
                out.translation_errors += 1
                self._emit("outcome", out.message)
                return out
            expression = tr.expression
        expr = canonical(expression, self.voc)
        self._shown: set[str] = set(named_classes(expr, self.voc))
        self._left_open: set[str] = set()  # classes the user answered "either" about
        cands = yield from self._candidates(expr)
        out.candidates = cands
        out.expression = str(expr)
        if not cands:
            out.status = Status.NOTHING_MATCHES
            what = describe_expression(expr, self.voc)
            codes, _, _ = self._state()
            seen = hasattr(self.values, "matching_cells") and self.values.matching_cells(codes, expr).any()
            out.message = f"I can see {what} but cannot reach it." if seen else f"I can't see {what} here."
            self._emit("outcome", out.message)
            return out
        self._emit("candidates", f"{len(cands)} candidate(s): " + ", ".join(c.words() for c in cands), candidates=cands)
        open_classes = set(differing_classes(cands, self.voc))  # what the words left open
        rejected: list[ObjectDesc] = []
        ask_next = self._strategy.asks_first
        while out.steps < self.max_steps:
            cands = [c for c in (yield from self._candidates(expr)) if c not in rejected]
            if not cands:
                out.status, out.message = Status.GAVE_UP, "nothing else here fits what you asked for."
                break
            target, reason, expr_after = self._resolve(expr, cands, ask_next)
            if target is None:
                break  # no answer / gave up, status already set
            expr = expr_after
            acted = expr if reason in ("asked", "unambiguous") else conjoin(expr, *[Token(t) for t in self.voc.full_expression_tokens(target)])
            out.expression = str(canonical(acted, self.voc))
            picked = yield from self._act(target)
            if out.first_pick is None and picked is not None:
                out.first_pick = picked
            if picked is None:
                out.status, out.message = Status.OUT_OF_STEPS, f"I ran out of steps before reaching the {target.words()}."
                break
            if picked != target:
                # the agent holds something it did not aim for (what it holds is part of its observation, the goal
                # buffer): put it back and try again
                out.wrong_pickups += 1
                if not self._drop():
                    out.status, out.message = Status.OUT_OF_STEPS, f"I picked up the {picked.words()} by mistake and ran out of steps."
                    break
                self._emit("drop", f"That is the {picked.words()}, not the {target.words()}: I put it down again.")
                continue
            if reason in ("asked", "unambiguous"):
                out.picked = picked
                out.status, out.message = Status.DONE, f"I picked up the {picked.words()}."
                break
            # a pick the user did not specify: show it, take a rejection
            if isinstance(self.user, SimulatedUser):
                self.user.last_pick = picked
            confirm = self.rule == "thesis" if self.confirm_picks is None else self.confirm_picks
            if confirm:  # the thesis' protocol: the pick is confirmed
                out.confirmations += 1
                reply = self.user.answer(Question(f"I picked up the {picked.words()}{reason}. Is that the one you wanted? (Enter accepts, or say which one)", QuestionKind.CONFIRM))
            else:  # act, then let the person correct: the pick is said with its reason and the way to change it
                out.announced = [c for c in open_classes if c not in self._shown]
                reply = self.user.answer(Question(f"I picked up the {picked.words()}{reason}. "
                                                  f"{how_to_correct(picked, cands, self.voc)}", QuestionKind.PICK))
            if not is_rejection(reply):
                out.picked = picked
                out.status, out.message = Status.DONE, f"I picked up the {picked.words()}."
                break
            out.answers.append(reply)
            out.wrong_pickups += 1
            out.announced = None  # turned down: what it left open is not accepted
            rejected.append(picked)
            if not self._drop():
                out.status, out.message = Status.OUT_OF_STEPS, f"I ran out of steps holding the {picked.words()}."
                break
            self._emit("drop", f"Sorry. I put the {picked.words()} down again.")
            ask_next = self._strategy.asks_after_rejection
            correction = correction_text(reply)
            if correction:
                tr = self.translate(correction)
                narrowed = conjoin(expr, tr.expression) if tr.ok and tr.expression is not None else None
                left = [c for c in (yield from self._candidates(narrowed)) if c not in rejected] if narrowed is not None else []
                if left:
                    expr = narrowed
                    self._shown |= set(named_classes(tr.expression, self.voc))
                else:
                    # never act on a correction that fits nothing here: say so, and ask among what is left
                    said = describe_expression(narrowed, self.voc) if narrowed is not None else None
                    self._emit("message", f"I can't see {said} here." if said else (tr.error or "I did not get that."))
                    ask_next = True
        else:
            out.status, out.message = Status.OUT_OF_STEPS, "I ran out of steps."
        if out.picked is not None:
            if rejected or (out.confirmations and out.status == Status.DONE):
                # the user accepted this pick, or rejected the others until it was left: a choice in every class
                # the words left open
                self._shown |= open_classes
            self._shown -= self._left_open
            if out.announced is not None:
                out.announced = [c for c in out.announced if c not in self._left_open]
            out.shown = [c for c in self.voc.class_names if c in self._shown and out.picked.get(c) is not None]
        if out.announced is None or out.status != Status.DONE:  # a pick said already is not said again
            self._emit("outcome", out.message)
        return out

    def _confirmed(self, tr, tries: int = 2):
        """A reading marked for confirmation read back to the user: yes (or Enter) acts on it, no asks for another
        wording, anything else is that other wording (translated and, if need be, confirmed in turn)."""
        out = self.outcome
        assert out is not None
        while tr.ok and getattr(tr, "confirm", False) and tries > 0:
            tries -= 1
            reading = tr.expression
            said = "anything at all" if reading is None else say_expression(reading, self.voc)
            question = Question(f"You'd like {said}, right? (Enter or yes acts on it; no, or say it another way)",
                                QuestionKind.CONFIRM_READING)
            question.reading = reading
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
                return _Refused(tr.text, "Then please say it another way")
            out.answers.append(reply)
            tr = self.translate(reply)
        if tr.ok and getattr(tr, "confirm", False):
            return _Refused(tr.text, "I am still not sure what you mean: please say it another way")
        return tr

    def _resolve(self, expr: Expr, cands: list[ObjectDesc], ask: bool) -> tuple[ObjectDesc | None, str, Expr]:
        """Choose the target among the candidates: returns (target, reason, expression)."""
        out = self.outcome
        assert out is not None
        if len(set(cands)) == 1:
            return cands[0], "unambiguous", expr
        chosen = None if ask else self._strategy.choose(self, expr, cands)
        return chosen if chosen is not None else self._ask(expr, cands)

    def profile_choice(self, expr: Expr, cands: list[ObjectDesc], confident_only: bool) -> tuple[ObjectDesc | None, str, Expr]:
        """Choose by the profile, under the loop's rule; ``confident_only``: where the rule is not confident, ask
        about what it could not decide (else pick anyway)."""
        if self.rule == "risk":
            return self._resolve_risk(expr, cands, confident_only)
        chosen, undecided = profile_choice(cands, self.voc, self.profile, confident_only=confident_only)
        remaining = [c for c in cands if all(c.get(k) == v for k, v in chosen.items())]
        if len(set(remaining)) == 1 or (not confident_only and remaining):
            target = remaining[0] if len(set(remaining)) == 1 else self.rng.choice(remaining)
            why = ", ".join(f"{v}" for v in chosen.values())
            return target, f" (you usually choose {why})" if why else " (chosen at random)", expr
        # not confident: ask about what the profile could not decide
        expr = conjoin(expr, *[Token(self.voc.token_of(v)) for v in chosen.values()])
        return self._ask(expr, remaining)

    def _resolve_risk(self, expr: Expr, cands: list[ObjectDesc], confident_only: bool) -> tuple[ObjectDesc | None, str, Expr]:
        """The risk rule: pick when P(pick is wanted) >= 1 - risk (not ``confident_only``: always pick), else ask
        one question (the fewest expected follow-ups) and look again."""
        rule = RiskRule(self.risk)
        probs = self.preferences or {c: self.profile.posterior(c) for c in self.voc.class_names}
        while True:
            if len(set(cands)) == 1:
                return cands[0], "asked", expr
            if not confident_only or rule.confident(cands, probs):
                target, p = rule.pick(cands, probs)
                return target, pick_reason(target, cands, self.profile, probs, p, self.prior_source, self.voc), expr
            asked = self._ask_one(expr, cands, rule.question(cands, probs, self.voc))
            if asked is None:
                return None, "", expr
            expr, cands = asked  # "either" leaves one candidate: the loop picks it as asked

    def _ask_one(self, expr: Expr, cands: list[ObjectDesc], cls: str) -> tuple[Expr, list[ObjectDesc]] | None:
        """Ask about ``cls`` (up to MAX_ASKS tries): the narrowed expression and candidates ("either": the nearest
        alone), or None when there was no usable answer (status set)."""
        out = self.outcome
        assert out is not None
        opts = options(cands, cls, self.voc)
        question = Question(self.voc.attribute_class(cls).question(opts), QuestionKind.CLARIFY, opts)
        tries = empties = 0
        while tries < MAX_ASKS:
            out.questions.append(str(question))
            self._emit("question", str(question))
            try:
                reply = self.user.answer(question)
            except NoAnswer as exc:
                out.status, out.message = Status.NO_ANSWER, str(exc)
                return None
            if not reply.strip() and empties < MAX_EMPTY:  # an empty Enter asks again without using a try
                empties += 1
                out.questions.pop()
                question = Question(self.voc.attribute_class(cls).question(opts), QuestionKind.CLARIFY, opts)
                continue
            tries += 1
            out.answers.append(reply)
            tr = self.translate(reply)
            by_place = self._by_place(expr, cands, tr)
            if by_place is not None:  # "the left one", "the one nearest you": the candidates in that place
                left = by_place
                if left and len(set(left)) < len(set(cands)):
                    if len(set(left)) == 1:
                        return conjoin(expr, *[Token(t) for t in self.voc.full_expression_tokens(left[0])]), left
                    return expr, left
                where = tr.task.describe("one").removeprefix("pick up ")
                lead = (f"None of them is {where} that I can tell." if not left else
                        f"{'Both' if len(set(cands)) == 2 else 'All of them'} fit {tr.text.strip()!r}.")
                question = Question(f"{lead} " + self.voc.attribute_class(cls).question(opts) + WAY_OUT, QuestionKind.CLARIFY, opts)
                continue
            if tr.ok and tr.no_preference:
                nearest = cands[0]  # candidates are ordered by value: the nearest first
                self._left_open |= set(differing_classes(cands, self.voc))
                return conjoin(expr, *[Token(t) for t in self.voc.full_expression_tokens(nearest)]), [nearest]
            if getattr(tr, "error_kind", None) == "none_wanted":
                out.status, out.message = Status.NONE_WANTED, "Then none of these: tell me what you would like instead."
                return None
            if not tr.ok or tr.expression is None:
                out.translation_errors += 1
                said = example_for(tr.error or "I did not get that", opts[0], cls == "type")
                question = Question(f"Sorry, {said}{'' if said[-1] in '.?!' else '.'} "
                                    + self.voc.attribute_class(cls).question(opts) + WAY_OUT, QuestionKind.CLARIFY, opts)
                continue
            # the answer picks among the candidates the values found; it must leave some and drop some
            left = [c for c in cands if matches(tr.expression, c, self.voc)]
            if left and len(set(left)) < len(set(cands)):
                self._shown |= set(named_classes(tr.expression, self.voc))
                return conjoin(expr, tr.expression), left
            if not left:
                words = describe_expression(tr.expression, self.voc).split(" ", 1)[1]  # "green object", "red key"
                words = words.removesuffix(" object") + " one" if words.endswith(" object") else words
                lead = f"There is no {words} among them."
            else:
                lead = f"{'Both' if len(set(cands)) == 2 else 'All of them'} fit {tr.text.strip()!r}."
            question = Question(f"{lead} " + self.voc.attribute_class(cls).question(opts) + WAY_OUT, QuestionKind.CLARIFY, opts)
        out.status, out.message = Status.GAVE_UP, f"I still don't know which one you mean after {MAX_ASKS} tries, so I stopped."
        return None

    def _by_place(self, expr: Expr, cands: list[ObjectDesc], tr) -> list[ObjectDesc] | None:
        """The candidates an answer by place picks ("the left one", "the red one at the top", "the one nearest
        you"), where the learned values find their objects; None when the answer names no place."""
        task = getattr(tr, "task", None)
        if not tr.ok or task is None or task.place is None or task.verb.value != "pick up":
            return None
        from robotask.core.agent import place_cells
        from robotask.core.language.task import Place

        fits = [c for c in cands if tr.expression is None or matches(tr.expression, c, self.voc)]
        if task.place is Place.NEAREST:
            return fits[:1]  # the candidates come nearest first
        codes, pose, _ = self._state()
        narrowed = conjoin(expr, tr.expression) if tr.expression is not None else expr
        cells = place_cells(self.values, codes, task.place, tuple(int(v) for v in pose[0]), narrowed, tr.anchor)
        return [c for c in fits if (self.values.matching_cells(
            codes, conjoin(*[Token(t) for t in self.voc.full_expression_tokens(c)])) & cells).any()]

    def _ask(self, expr: Expr, cands: list[ObjectDesc]) -> tuple[ObjectDesc | None, str, Expr]:
        """Ask until one candidate is left, each question about the class with the fewest expected follow-ups."""
        while len(set(cands)) > 1:
            asked = self._ask_one(expr, cands, best_class(cands, self.voc, self.profile))
            if asked is None:
                return None, "", expr
            expr, cands = asked
        return cands[0], "asked", expr

    def _act(self, target: ObjectDesc) -> Generator[ValueRequest, torch.Tensor, ObjectDesc | None]:
        """Follow the learned policy for ``target`` until a pickup; returns what was picked up (None: out of steps).

        Where the agent comes back to a state, it takes the best action it has not yet taken there."""
        out = self.outcome
        assert out is not None
        goal = self.voc.goal_index[target]
        env = self.env
        tried: dict[tuple[bytes, bytes], set[int]] = {}  # actions taken from each state of this approach
        while out.steps < self.max_steps:
            codes, pose, here = self._state()
            values = yield ValueRequest(self.values, codes, pose, goal)
            action = untried_best(values, tried.setdefault(here, set()))
            tried[here].add(action)
            _, _, _, _, info = env.step(action)  # type: ignore[attr-defined]
            out.steps += 1
            self._emit("step", ACTION_WORDS[Action(action)], action=action)
            if action == PICKUP and "picked" in info:
                self._emit("pickup", f"picked up the {info['picked'].words()}")
                return info["picked"]
        return None

    def _drop(self) -> bool:
        """Put down what the agent holds, if the step budget allows (returns whether it did)."""
        out = self.outcome
        assert out is not None
        if out.steps >= self.max_steps:
            return False
        self.env.step(DROP)  # type: ignore[attr-defined]
        out.steps += 1
        self._emit("step", "drop", action=DROP)
        return True





def how_to_correct(picked: ObjectDesc, cands: list[ObjectDesc], voc: Vocabulary) -> str:
    """How to change a pick, with an example drawn from the other candidates ("say 'no, the blue one' to change
    it")."""
    for cls in differing_classes(cands, voc):
        other = next((v for v in options(cands, cls, voc) if v != picked.get(cls)), None)
        if other is not None:
            example = f"no, the {other}" if voc.attribute_class(cls).name == "type" else f"no, the {other} one"
            return f"Say \"{example}\" to change it."
    return "Say \"no\" to change it."


def is_rejection(reply: str) -> bool:
    """Whether ``reply`` turns down a pick ("no", "no, the blue one", "wrong", "not that one")."""
    words = reply.strip().lower().replace(",", " ").split()
    return bool(words) and (words[0] in REJECTIONS or " ".join(words[:2]) in REJECTIONS)


def correction_text(reply: str) -> str:
    """The part of a rejection that says what was wanted ("no, the blue one" -> "the blue one")."""
    words = reply.strip().replace(",", " ").split()
    while words and words[0].lower() in ("no", "nope", "wrong", "not", "that", "this", "n", "i", "wanted", "want"):
        words.pop(0)
    return " ".join(words)


def describe_expression(expr: Expr, voc: Vocabulary) -> str:
    """Words for an expression: ``pickup_purple AND pickup_key`` -> "a purple key"."""
    from robotask.core.expr import Not, Or

    def words(e: Expr) -> str:
        if isinstance(e, Token):
            return voc.value_of(e.name)
        if isinstance(e, Not):
            return "non-" + words(e.operand)
        if isinstance(e, Or):
            return " or ".join(words(o) for o in e.operands)
        parts = sorted(e.operands, key=lambda o: 1 if isinstance(o, Token) and voc.token_class.get(o.name) == "type" else 0)
        return " ".join(words(o) for o in parts)

    text = words(expr)
    if not any(isinstance(t, Token) and voc.token_class.get(t.name) == "type" for t in ([expr] if isinstance(expr, Token) else getattr(expr, "operands", ()))):
        text += " object"
    return ("an " if text[0] in "aeiou" else "a ") + text


def say_expression(expr: Expr, voc: Vocabulary) -> str:
    """A reading in words, for confirmation: "a box or a key", "anything but the purple ball", "a ball that is
    not red"."""
    from robotask.core.expr import Not, Or

    def noun_phrase(tokens: list[Token], article: bool = True) -> str:
        values = [voc.value_of(t.name) for t in tokens]
        types = [v for t, v in zip(tokens, values) if voc.token_class.get(t.name) == "type"]
        adjectives = [v for t, v in zip(tokens, values) if voc.token_class.get(t.name) != "type"]
        text = " ".join(adjectives + (types or ["one" if adjectives else "thing"]))
        return (("an " if text[0] in "aeiou" else "a ") + text) if article else text

    def words(e: Expr) -> str:
        if isinstance(e, Token):
            return noun_phrase([e])
        if isinstance(e, Not):
            return "anything but " + words(e.operand)
        if isinstance(e, Or):
            if all(isinstance(o, Token) for o in e.operands):
                values = [voc.value_of(o.name) for o in e.operands]
                return "something " + " or ".join(values) if not any(voc.token_class[o.name] == "type" for o in e.operands) else " or ".join(words(o) for o in e.operands)
            return " or ".join(words(o) for o in e.operands)
        tokens = [o for o in e.operands if isinstance(o, Token)]
        rest = [o for o in e.operands if not isinstance(o, Token)]
        text = noun_phrase(tokens) if tokens else "something"
        clauses = []
        for r in rest:
            if isinstance(r, Not):
                clauses.append("not " + (voc.value_of(r.operand.name) if isinstance(r.operand, Token) else words(r.operand)))
            elif isinstance(r, Or) and all(isinstance(o, Token) for o in r.operands):
                clauses.append(" or ".join(voc.value_of(o.name) for o in r.operands))
            else:
                clauses.append(words(r))
        return text + ("" if not clauses else " that is " + " and ".join(clauses))

    return words(canonical(expr, voc))


def named_classes(expr: Expr, voc: Vocabulary) -> list[str]:
    """The classes whose value ``expr`` states outright: its tokens, or those of a top-level AND (a value under
    NOT or inside OR names no single value)."""
    from robotask.core.expr import And

    parts = expr.operands if isinstance(expr, And) else (expr,)
    return [voc.token_class[p.name] for p in parts if isinstance(p, Token)]


def pick_reason(picked: ObjectDesc, cands: list[ObjectDesc], profile: Profile, probs: dict[str, dict[str, float]],
                p: float, prior_source: str, voc: Vocabulary) -> str:
    """Why the risk rule picked ``picked``, in words that claim no more than the profile shows: "you usually
    choose red: 7 of 9 times" only with at least 3 counted choices and a posterior of 0.5 or more; else "you chose
    red last time", "most people here choose red", or "a guess"."""
    parts = []
    for cls in differing_classes(cands, voc):
        value = picked.get(cls)
        n, f = profile.total(cls), profile.counts[cls][value]
        last = next((e.values[cls] for e in reversed(profile.events) if cls in e.values), None)
        if n >= 3 and probs[cls][value] >= 0.5 and f > n / 2:
            parts.append(f"you usually choose {value}: {f} of {n} times")
        elif last == value:
            parts.append(f"you chose {value} last time")
        elif prior_source == "population" and probs[cls][value] == max(probs[cls][v] for v in options(cands, cls, voc)):
            parts.append(f"most people here choose {value}")
        else:
            parts.append(f"a guess at {value}")
    return f" ({'; '.join(parts)}; {p:.0%} sure)" if parts else f" ({p:.0%} sure)"
