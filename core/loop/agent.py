"""The public agent: the next action for a minigrid room and an instruction, from the learned values alone.

>>> import gymnasium as gym
>>> from robotask.core.loop.agent import Agent
>>> agent = Agent.for_world("two")                                    # doctest: +SKIP
>>> env = gym.make("BabyAI-GoToLocal-v0"); obs, _ = env.reset(seed=1)  # doctest: +SKIP
>>> plan = agent.start(env, obs["mission"])                           # doctest: +SKIP
>>> while not plan.done:                                              # doctest: +SKIP
...     obs, reward, terminated, truncated, _ = env.step(plan.act())
...     plan.observe(terminated, truncated)

A plan is the one interaction loop (:mod:`robotask.core.loop.interaction`) with nobody to ask: where the words fit
several objects, any of them will do and the learned values take the nearest ("a key" = any key, BabyAI's
meaning). The room is read through the one layout builder (:func:`robotask.core.world.layout_of_grid`) from any
minigrid grid of box / ball / key objects; the instruction through the translator (verb, place and the object's
words), once. Places relative to the agent keep BabyAI's meaning: relative to the pose the agent had when the
instruction was given. How each verb is acted out is :mod:`robotask.core.loop.acting`'s.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from robotask.core.artifacts import shipped_artifact
from robotask.core.backends import Backend, set_threads
from robotask.core.dynamics import ACTION_WORDS, Action
from robotask.core.errors import RobotaskError
from robotask.core.kinds import Outcome, Status
from robotask.core.language.mission import DoorClause, clauses, door_clause, door_object
from robotask.core.language.model import Translation, Translator
from robotask.core.language.task import Task, Verb, read_task
from robotask.core.loop.acting import Act, Step
from robotask.core.loop.batching import Values, answer
from robotask.core.loop.interaction import Interaction
from robotask.core.loop.request import Request, request_of
from robotask.core.loop.seen import ObservationError, SeenMap
from robotask.core.loop.users import NoUser
from robotask.core.profile import Profile
from robotask.core.spec import WorldSpec
from robotask.core.values import ValueFunctions


class Refusal(RobotaskError):
    """An instruction the agent cannot carry out here, with the reason in words (``reason`` names the kind)."""

    def __init__(self, message: str, reason: Status) -> None:
        super().__init__(message)
        self.reason = reason


MAX_REQUESTS = 500
"""Value requests one decision may make before the plan gives up (a decision makes a few; more means a loop that
no longer acts)."""
HORIZON = 400
"""How far the policy plans (its step budget): an observation does not say the environment's own."""


class Agent:
    """The learned value functions and translator of one world, ready to play any room of that world."""

    def __init__(self, values: ValueFunctions, translator: Translator) -> None:
        self.values, self.translator = values, translator
        self.voc = values.voc

    @classmethod
    def for_world(
        cls,
        world: str = "two",
        models: Path | None = None,
        threads: int | None = 1,
        backend: Backend | str = Backend.NUMPY,
    ) -> Agent:
        """The shipped (or ``models``') value functions and translator of ``world``, run by ``backend`` (numpy:
        no torch import; torch: sets its threads)."""
        set_threads(threads, backend)
        return cls(
            ValueFunctions.load(shipped_artifact("values", world, models), world, backend=backend),
            Translator.load(shipped_artifact("translator", world, models), world, backend=backend),
        )

    def read(self, instruction: str) -> Translation:
        """The translation of ``instruction``; a :class:`Refusal` names what cannot be done, or that the two
        readings differ (there is nobody to ask)."""
        tr = self.translator.translate(instruction)
        task = read_task(instruction)
        if task.refused == "open":
            raise Refusal(f"I can open doors only, and {instruction!r} names no door", Status.UNSUPPORTED_VERB)
        if task.refused is not None:
            raise Refusal(
                f"I can't {task.refused} things: I can pick them up, go to them, put them next to "
                "another object, drop them and open doors",
                Status.UNSUPPORTED_VERB,
            )
        if not tr.ok:
            raise Refusal(tr.error or f"I did not understand {instruction!r}", Status.NOT_UNDERSTOOD)
        if tr.confirm:
            raise Refusal(f"I am not sure what {instruction!r} means (my two readings differ)", Status.UNSURE)
        return tr

    def read_mission(self, mission: str) -> list[Clause]:
        """The clauses of a BabyAI mission in the order they are carried out ("A, then B", "A after you B", "A and
        B"; :func:`robotask.core.language.mission.clauses`), each read once: a door clause by its colour and place,
        any other through the translator. A :class:`Refusal` names the first clause that cannot be done."""
        read = []
        for text in clauses(mission):
            door = door_clause(text)
            if door is not None:
                read.append(Clause(text, Task(door.verb, text), None, Request(door.verb, None, door=door)))
                continue
            task = read_task(text)
            anchor = door_object(task.anchor_text) if task.verb is Verb.PUT_NEXT_TO and task.anchor_text else None
            if anchor is not None and not task.held:  # put it next to a door
                tr = self.read(replace(task, verb=Verb.PICK_UP, anchor_text=None).describe())  # its place kept
                obj = request_of(tr, self.voc)
                if obj is None or obj.obj is None:
                    raise Refusal(f"I did not understand {task.object_text!r}", Status.NOT_UNDERSTOOD)
                request = Request(Verb.PUT_NEXT_TO, obj.obj, anchor_door=DoorClause(Verb.PUT_NEXT_TO, *anchor))
                read.append(Clause(text, task, None, request))
                continue
            tr = self.read(text)
            read.append(Clause(text, tr.task or task, tr, None))
        return read

    def policy(self, horizon: int = HORIZON) -> Policy:
        """The agent as a policy driven by observations alone (see :class:`Policy`)."""
        return Policy(self, horizon)

    def next_action(self, grid: Any, pose: tuple[int, int, int], instruction: str, steps_left: int) -> int:
        """The next action for a minigrid ``grid`` with the agent at ``pose`` (x, y, heading) and ``instruction``,
        without an environment: a plan of one step (places relative to the agent refer to ``pose``)."""
        return self.start(_State(grid, pose, steps_left), instruction).act()

    def start(self, env: Any, instruction: str) -> Plan:
        """A plan for ``instruction`` in the environment ``env`` (a minigrid env or wrapper, already reset); the
        agent's pose now is the one that places such as "on your left" refer to. Raises :class:`Refusal` when the
        instruction cannot be carried out here."""
        tr = self.read(instruction)
        base = env.unwrapped
        left = int(base.max_steps - base.step_count)
        # the recurrence plans as far as this environment's own step budget
        values = self.values.serving(WorldSpec(self.voc.world, base.grid.width - 2, 0, int(base.max_steps)))
        loop = Interaction(env, values, self.translator.translate, NoUser(), Profile(self.voc), "q", max_steps=left)
        return Plan(values, tr.task or read_task(instruction), loop.decisions(instruction, translation=tr))


class Policy:
    """The agent driven by observations alone: :meth:`reset` with an episode's first observation, then
    :meth:`act` with each observation the environment returns (``image``, ``direction``, ``mission``; no
    environment, no grid). Its memory is a map of what it has seen (:class:`robotask.core.loop.seen.SeenMap`);
    where nothing it has seen fits the words, it goes where it can see more, as the learned values say."""

    def __init__(self, agent: Agent, horizon: int = HORIZON) -> None:
        self.agent, self.horizon = agent, horizon
        self.plan: Plan | None = None
        # which locked doors what is held opens: as the door reader reads it (without one, BabyAI's rule)
        self._map = SeenMap(agent.voc, agent.values.unlocks if agent.values.doors is not None else None)
        self._last: int | None = None

    def reset(self, obs: dict) -> None:
        """A new episode from its first observation (the mission read once); raises :class:`Refusal` when the
        mission cannot be carried out."""
        self._map.reset(obs)
        mission = obs.get("mission")
        if not isinstance(mission, str):
            raise ObservationError(f"the observation's mission is {mission!r}, not text")
        parts = self.agent.read_mission(mission)
        values = self.agent.values.serving(WorldSpec(self.agent.voc.world, 5, 0, self.horizon))
        loop = Interaction(
            None,
            values,
            self.agent.translator.translate,
            NoUser(),
            Profile(self.agent.voc),
            "q",
            max_steps=self.horizon,
            seen=self._map,
            places_from_start=True,
        )
        self.plan = Plan(values, parts[-1].task, _in_turn(loop, parts))
        self._last = None

    def act(self, obs: dict) -> int:
        """The next action for the observation the last one led to (the first: the one :meth:`reset` was given);
        raises :class:`Refusal` when the words' object cannot be found or reached."""
        if self.plan is None:
            raise ObservationError("reset the policy with the episode's first observation before acting")
        if self._last is not None:
            self._map.observe(self._last, obs)
            self.plan.observe(False, False)
        if self._last == Action.DONE:  # done as the mission was read, and the episode goes on: say so, never idle
            raise Refusal(
                "I did what I read the mission to ask, but the episode did not end: I read it wrongly",
                Status.GAVE_UP,
            )
        self._last = self.plan.act()
        return self._last


@dataclass(frozen=True)
class Clause:
    """One clause of a mission, read: its words, its task, and its translation or (a door) its request."""

    text: str
    task: Task
    translation: Translation | None
    request: Request | None


def _in_turn(loop: Interaction, parts: list[Clause]) -> Generator[Step, Any, Outcome]:
    """The loop's decisions for each clause in turn, in what the agent has seen so far; the first clause not done
    ends the mission (its outcome)."""
    out: Outcome | None = None
    for part in parts:
        out = yield from loop.decisions(part.text, translation=part.translation, request=part.request)
        if out.status != Status.DONE:
            break
    assert out is not None
    return out


class _State:
    """What a plan reads of an environment, for a grid and a pose given without one."""

    def __init__(self, grid: Any, pose: tuple[int, int, int], steps_left: int) -> None:
        self.grid, self.agent_pos, self.agent_dir = grid, (int(pose[0]), int(pose[1])), int(pose[2])
        self.max_steps, self.step_count, self.carrying = int(steps_left), 0, None

    @property
    def unwrapped(self) -> _State:
        return self


class Plan:
    """One instruction being carried out: :meth:`act` gives the next action, :meth:`observe` takes the
    environment's own ``terminated`` / ``truncated``. The loop runs up to its first action when the plan is made,
    so that a refusal is raised at once."""

    def __init__(self, values: Values, task: Task, steps: Generator[Step, Any, Outcome]) -> None:
        self.values, self.task, self._steps = values, task, steps
        self.done = False
        self.actions: list[int] = []
        self.outcome: Outcome | None = None
        self.decision_ms: list[float] = []
        """The time each decision took (the loop's work up to its next action), in milliseconds."""
        self._next = self._advance(None)

    def _advance(self, sent: Any) -> int | None:
        """Run the loop to its next action (None: it is over), answering its value requests on the way; a loop that
        asks for :data:`MAX_REQUESTS` values without acting is stopped with a :class:`Refusal` (never a hang)."""
        t0 = time.perf_counter()
        try:
            for _ in range(MAX_REQUESTS):
                try:
                    request = self._steps.send(sent)
                except StopIteration as stop:
                    self.outcome = stop.value
                    return None
                if isinstance(request, Act):
                    return request.action
                sent = answer(request)
            self._steps.close()
            raise Refusal("I found no way to go on from here", Status.GAVE_UP)
        finally:
            self.decision_ms.append(1000 * (time.perf_counter() - t0))

    def act(self) -> int:
        """The next action (an :class:`Action`, as minigrid numbers it); raises :class:`Refusal` when the loop
        ended without doing what was asked (nothing the words fit can be reached, say)."""
        action = self._next if self._next is not None or self.outcome is not None else self._advance(None)
        self._next = None
        if action is None:
            self.done = True
            outcome = self.outcome
            if outcome is not None and outcome.status != Status.DONE:
                raise Refusal(outcome.message.rstrip("."), outcome.status)
            return self._record(Action.DONE)
        return self._record(action)

    def _record(self, action: int) -> int:
        self.actions.append(int(action))
        return int(action)

    def observe(self, terminated: bool, truncated: bool) -> None:
        """The environment's verdict on the last step: the plan is over when it terminated or ran out of steps.
        Otherwise the loop goes on to its next action."""
        if terminated or truncated:
            self.done = True
            return
        self._next = self._advance(None)
        if (
            self._next is None
            and self.outcome is not None
            and self.outcome.status == Status.DONE
            and self.task.verb is not Verb.GO_TO
        ):
            self.done = True


def perform(plan: Plan, env: Any, on_step: Callable[[str], None] | None = None) -> Outcome:
    """Step ``env`` with the plan's actions until it is done (robotask's own room terminates on its scene's goal,
    which is not the request, so its ``terminated`` is left aside); the loop's outcome."""
    try:
        while not plan.done:
            action = plan.act()
            if action == Action.DONE:
                break
            _, _, _, truncated, _ = env.step(action)
            if on_step is not None:
                on_step(ACTION_WORDS[Action(action)])
            plan.observe(False, truncated)
    except Refusal:
        pass
    assert plan.outcome is not None or plan.done
    return plan.outcome or Outcome("", None, [], status=Status.OUT_OF_STEPS, message="I ran out of steps.")
