"""The public agent: the next action for a minigrid room and an instruction, from the learned values alone.

>>> import gymnasium as gym
>>> from robotask.core.loop.agent import Agent
>>> agent = Agent.for_world("two")                                    # doctest: +SKIP
>>> env = gym.make("BabyAI-GoToLocal-v0"); obs, _ = env.reset(seed=1)  # doctest: +SKIP
>>> plan = agent.start(env, obs["mission"])                           # doctest: +SKIP
>>> while not plan.done:                                              # doctest: +SKIP
...     obs, reward, terminated, truncated, _ = env.step(plan.act())
...     plan.observe(terminated, truncated)

The room is read through the one layout builder (:func:`robotask.core.world.layout_of_grid`) from any minigrid grid
of box / ball / key objects; the instruction through :func:`robotask.core.language.task.read_task` (verb and place)
and the translator (the object's words). There is no user here: where the words fit several objects, the agent
takes the nearest by the values ("a key" = any key). Places relative to the agent keep BabyAI's meaning: relative
to the pose the agent had when the instruction was given.

How each verb gets its values from the value-iteration network:
- pick up / go to: the composed pickup values of the object's expression; go to is done when the best action is to
  pick up (the agent faces a matching object), without picking it up.
- put X next to Y: first pick up X; then the recurrence is run over a view of the room in which every free cell next
  to a Y (as the learned values find Y) holds a marker object and every real object is a wall, so that the pickup
  values of the marker lead to facing such a cell; the agent drops X there instead of picking anything up.
- a place: objects outside it are shown to the network as walls (they block the way as they do, and can never be
  the target); which cells hold objects is read from the network's own map.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robotask.core.dynamics import ACTION_WORDS, DIR_VEC, EMPTY, FIRST_OBJECT, PICKUP, WALL, Action
from robotask.core.errors import RobotaskError
from robotask.core.expr import Expr, Or, Token, canonical, conjoin
from robotask.core.language.task import Place, Task, Verb, read_task


class Refusal(RobotaskError):
    """An instruction the agent cannot carry out here, with the reason in words (``reason`` names the kind)."""

    def __init__(self, message: str, reason: str) -> None:
        super().__init__(message)
        self.reason = reason


def set_threads(threads: int | None = 1) -> None:
    """Set torch's threads as the CLI does (one thread: a decision is a few small arrays)."""
    import torch

    if threads:
        torch.set_num_threads(threads)


class Agent:
    """The learned value functions and translator of one world, ready to play any room of that world."""

    def __init__(self, values: Any, translator: Any) -> None:
        self.values, self.translator = values, translator
        self.voc = values.voc

    @classmethod
    def for_world(cls, world: str = "two", models: Path | None = None, threads: int | None = 1) -> Agent:
        """The shipped (or ``models``') value functions and translator of ``world``; sets torch's threads."""
        from robotask.core.artifacts import shipped_artifact
        from robotask.core.language.model import Translator
        from robotask.core.values import ValueFunctions

        set_threads(threads)
        return cls(ValueFunctions.load(shipped_artifact("values", world, models), world),
                   Translator.load(shipped_artifact("translator", world, models), world))

    def read(self, instruction: str) -> tuple[Task, Expr | None, Expr | None]:
        """The task of ``instruction`` and the expressions of its object (and anchor); a :class:`Refusal` names
        what cannot be done."""
        task = read_task(instruction)
        if task.refused is not None:
            raise Refusal(f"I can't {task.refused} things: I can pick them up, go to them, put them next to "
                          "another object and drop them", "verb")
        if task.verb is Verb.DROP:
            return task, None, None
        expr = self._expression(task.object_text)
        anchor = self._expression(task.anchor_text) if task.anchor_text is not None else None
        return task, expr, anchor

    def _expression(self, text: str) -> Expr:
        tr = self.translator.translate(text)
        if not tr.ok:
            raise Refusal(tr.error or f"I did not understand {text!r}", tr.error_kind or "not-understood")
        if tr.confirm:  # the two readings differ and there is nobody to ask
            raise Refusal(f"I am not sure what {text!r} means (my two readings differ)", "unsure")
        if tr.no_preference or tr.expression is None:
            return Or(tuple(Token(t) for t, c in self.voc.token_class.items() if c == "type"))
        return canonical(tr.expression, self.voc)

    def next_action(self, grid: Any, pose: tuple[int, int, int], instruction: str, steps_left: int) -> int:
        """The next action for a minigrid ``grid`` with the agent at ``pose`` (x, y, heading) and ``instruction``,
        without an environment: a plan of one step (places relative to the agent refer to ``pose``)."""
        state = _State(grid, pose, steps_left)
        return self.start(state, instruction).act()

    def start(self, env: Any, instruction: str) -> Plan:
        """A plan for ``instruction`` in the environment ``env`` (a minigrid env or wrapper, already reset); the
        agent's pose now is the one that places such as "on your left" refer to."""
        from robotask.core.spec import WorldSpec

        task, expr, anchor = self.read(instruction)
        base = env.unwrapped
        pose = (int(base.agent_pos[0]), int(base.agent_pos[1]), int(base.agent_dir))
        # the recurrence plans as far as this environment's own step budget
        spec = WorldSpec(self.voc.world, base.grid.width - 2, 0, int(base.max_steps))
        plan = Plan(self.values.serving(spec), self.voc, env, task, expr, anchor, pose)
        if anchor is not None:
            codes = plan._layout()[0]
            if not plan.values.matching_cells(codes, anchor).any():
                from robotask.core.loop.phrasing import describe_expression

                raise Refusal(f"I can't see {describe_expression(anchor, self.voc)} here", "nothing-matches")
        return plan


class _State:
    """What a plan reads of an environment, for a grid and a pose given without one."""

    def __init__(self, grid: Any, pose: tuple[int, int, int], steps_left: int) -> None:
        self.grid, self.agent_pos, self.agent_dir = grid, (int(pose[0]), int(pose[1])), int(pose[2])
        self.max_steps, self.step_count, self.carrying = int(steps_left), 0, None

    @property
    def unwrapped(self) -> _State:
        return self


@dataclass
class Plan:
    """One instruction being carried out: :meth:`act` gives the next action, :meth:`observe` takes the
    environment's own ``terminated`` / ``truncated``."""

    values: Any
    """The value functions serving this environment's room and step budget."""
    voc: Any
    env: Any
    task: Task
    expr: Expr | None
    """The object's expression (None for drop)."""
    anchor: Expr | None
    start_pose: tuple[int, int, int]
    done: bool = False
    carrying: bool = False
    actions: list[int] = field(default_factory=list)
    _tried: dict[tuple, set[int]] = field(default_factory=dict)
    _holding_blocker: bool = False
    _turns: int = 0
    _farthest: np.ndarray | None = None

    # --- what the agent sees ----------------------------------------------------------------------------------

    def _layout(self) -> tuple[np.ndarray, np.ndarray, int]:
        from robotask.core.world import layout_of_grid

        base = self.env.unwrapped
        codes = layout_of_grid(base.grid, self.voc)
        pose = np.array([int(base.agent_pos[0]), int(base.agent_pos[1]), int(base.agent_dir)])
        left = int(base.max_steps - base.step_count)
        return codes, pose, left

    def _in_place(self, codes: np.ndarray) -> np.ndarray:
        """(side, side) Boolean: the cells the task's place admits (see :func:`place_cells`); the farthest is fixed
        when the request was given, so that walking there does not change it."""
        if self.task.place is Place.FARTHEST:
            if self._farthest is None:
                self._farthest = place_cells(self.values, codes, Place.FARTHEST, self._pose(), self.expr)
            return self._farthest
        return place_cells(self.values, codes, self.task.place, self.start_pose, self.expr, self.anchor)

    def _pose(self) -> tuple[int, int, int]:
        base = self.env.unwrapped
        return int(base.agent_pos[0]), int(base.agent_pos[1]), int(base.agent_dir)

    def _view(self, codes: np.ndarray) -> np.ndarray:
        """The layout as the network is shown it for the current phase (see the module's notes)."""
        values = self.values
        objects = values.object_cells(codes)
        if self.task.verb is Verb.PUT_NEXT_TO and self.carrying:
            near = _next_to(values.matching_cells(codes, self.anchor))
            near &= (codes == EMPTY) & ~objects  # the agent's own cell too: it steps off and turns to face it
            view = np.where(objects, WALL, codes).astype(np.uint8)
            view[near] = FIRST_OBJECT + _MARKER
            return view
        view = codes.copy()
        view[objects & ~self._in_place(codes)] = WALL
        return view

    def _target(self) -> Expr:
        if self.task.verb is Verb.PUT_NEXT_TO and self.carrying:
            return conjoin(*[Token(t) for t in self.voc.full_expression_tokens(self.voc.goals[_MARKER])])
        return self.expr

    # --- acting -----------------------------------------------------------------------------------------------

    def act(self) -> int:
        """The next action (an :class:`Action`, as minigrid numbers it); raises :class:`Refusal` when nothing the
        words fit can be reached."""
        from robotask.core.values.algebra import untried_best

        if self.task.verb is Verb.DROP:
            self.done = True
            return self._record(Action.DROP)
        codes, pose, left = self._layout()
        if self._holding_blocker:
            return self._record(self._put_blocker_aside(codes, pose, left))
        view = self._view(codes)
        target = self._target()
        q, mask = self.values.candidates(view[None], pose[None], [target], [max(left, 1)])[0]
        clearing = False
        if not mask.any():
            blocker = self._blocker(codes, view, pose, target, left)
            if blocker is None:
                raise self._why_not(codes, view, target)
            # the way is blocked: fetch the object in the way first (every other object shown as a wall)
            view = np.where(self.values.object_cells(codes), WALL, codes).astype(np.uint8)
            view[blocker] = codes[blocker]
            target = self._goal_expression(int(codes[blocker]) - FIRST_OBJECT)
            q, mask = self.values.candidates(view[None], pose[None], [target], [max(left, 1)])[0]
            clearing = True
        action_values = q[torch_mask(mask)].max(dim=0).values  # the best satisfiable goal per action
        key = (view.tobytes(), tuple(pose))
        tried = self._tried.setdefault(key, set())
        action = untried_best(action_values, tried) if tried else int(action_values.argmax())
        tried.add(action)
        if action == PICKUP:
            if clearing:
                self._holding_blocker = True
                return self._record(Action.PICKUP)
            return self._record(self._finish_with())
        return self._record(Action(action))

    # --- clearing the way -------------------------------------------------------------------------------------

    def _goal_expression(self, goal: int) -> Expr:
        return conjoin(*[Token(t) for t in self.voc.full_expression_tokens(self.voc.goals[goal])])

    def _reachable(self, view: np.ndarray, pose: np.ndarray, target: Expr, left: int) -> bool:
        return bool(self.values.candidates(view[None], pose[None], [target], [max(left, 1)])[0][1].any())

    def _blocker(self, codes: np.ndarray, view: np.ndarray, pose: np.ndarray, target: Expr, left: int):
        """An object whose removal lets the agent reach what the words fit (and that it can reach itself), as the
        learned values say; None when there is none, or nothing the words fit is in view."""
        if self.carrying or not self.values.matching_cells(view, target).any():
            return None
        wanted = self.values.matching_cells(view, target)
        walls = np.where(self.values.object_cells(codes), WALL, codes).astype(np.uint8)
        budget = max(left // 2, 1)  # leave steps to put it aside and fetch the target
        for cell in zip(*np.nonzero(self.values.object_cells(view) & ~wanted)):
            without = view.copy()
            without[cell] = EMPTY
            alone = walls.copy()
            alone[cell] = codes[cell]
            if self._reachable(without, pose, target, budget) and self._reachable(
                    alone, pose, self._goal_expression(int(codes[cell]) - FIRST_OBJECT), budget):
                return cell
        return None

    def _put_blocker_aside(self, codes: np.ndarray, pose: np.ndarray, left: int) -> Action:
        """Carrying an object that was in the way: drop it in front where the target stays reachable, else turn
        (and, after a full turn, step forward) to find such a cell."""
        x, y, d = (int(v) for v in pose)
        fx, fy = x + DIR_VEC[d][0], y + DIR_VEC[d][1]
        view = self._view(codes)
        if codes[fx, fy] == EMPTY and not self.values.object_cells(codes)[fx, fy]:
            placed = view.copy()
            placed[fx, fy] = WALL  # where it will stand: in the way like any wall
            if self._reachable(placed, pose, self._target(), left - 1):
                self._holding_blocker, self._turns = False, 0
                self._tried.clear()
                return Action.DROP
        if self._turns >= 3 and codes[fx, fy] == EMPTY:  # no cell around will do: move on and look again
            self._turns = 0
            return Action.FORWARD
        self._turns += 1
        return Action.LEFT

    def _finish_with(self) -> Action:
        """What facing the target means for the verb."""
        verb = self.task.verb
        if verb is Verb.GO_TO:
            self.done = True
            return Action.DONE
        if verb is Verb.PUT_NEXT_TO:
            if self.carrying:
                self.done = True
                return Action.DROP
            self.carrying = True
            self._tried.clear()
            return Action.PICKUP
        self.done = True
        return Action.PICKUP

    def _record(self, action: Action) -> int:
        self.actions.append(int(action))
        return int(action)

    def observe(self, terminated: bool, truncated: bool) -> None:
        """The environment's verdict on the last step: the plan is over when it terminated or ran out of steps."""
        if terminated or truncated:
            self.done = True

    def _why_not(self, codes: np.ndarray, view: np.ndarray, target: Expr) -> Refusal:
        from robotask.core.loop.phrasing import describe_expression

        values = self.values
        what = describe_expression(self.expr, self.voc)
        if self.task.verb is Verb.PUT_NEXT_TO and self.carrying:
            return Refusal(f"I can't reach a free cell next to {describe_expression(self.anchor, self.voc)}",
                           "unreachable")
        place = self.task.place
        place = "" if place is None or place is Place.NEAREST else (
            f" next to {describe_expression(self.anchor, self.voc)}" if place is Place.NEXT_TO else f" {place.value}")
        if values.matching_cells(view, target).any():
            return Refusal(f"I can see {what}{place} but cannot reach it", "unreachable")
        if place and values.matching_cells(codes, target).any():
            return Refusal(f"I can't see {what}{place}, but there is one elsewhere: which one do you mean (\"the "
                           f"nearest {what.split(' ', 1)[1]}\", say)?", "nothing-in-place")
        return Refusal(f"I can't see {what} here", "nothing-matches")


def _next_to(cells: np.ndarray) -> np.ndarray:
    """The cells above, below, left or right of any of ``cells`` (the border is wall, so nothing wraps)."""
    near = np.zeros_like(cells)
    for dx, dy in DIR_VEC:
        near |= np.roll(np.roll(cells, dx, axis=0), dy, axis=1)
    return near


def place_cells(values: Any, codes: np.ndarray, place: Place | None, pose: tuple[int, int, int], expr: Expr | None,
                anchor: Expr | None = None) -> np.ndarray:
    """(side, side) Boolean: the cells a place admits in the layout ``codes``, where objects are and what they are
    read from the learned values (:meth:`ValueFunctions.matching_cells`, the network's map).

    Args:
        values: the value functions serving the room.
        codes: the layout.
        place: the place (None or the nearest: every cell; the values' own choice of the nearest goal is the nearest).
        pose: the agent's pose the place refers to (when the request was given, for places relative to the agent;
            now, for the farthest).
        expr: what the words fit (the leftmost, the farthest, ... of these).
        anchor: the anchor of "next to".
    """
    ok = np.ones(codes.shape, dtype=bool)
    if place is None or place is Place.NEAREST:
        return ok
    if place is Place.NEXT_TO:
        return _next_to(values.matching_cells(codes, anchor))
    if place is Place.CORNER:
        inner = codes.shape[0] - 2
        ok[:] = False
        for x in (1, inner):
            for y in (1, inner):
                ok[x, y] = True
        return ok
    if place is Place.FARTHEST:
        return _farthest_cells(values, codes, pose, expr)
    if place.extreme is not None:
        axis, sign = place.extreme
        wanted = values.matching_cells(codes, expr)
        if not wanted.any():
            return wanted
        coords = np.nonzero(wanted)[axis]
        line = coords.max() if sign > 0 else coords.min()
        index = np.arange(codes.shape[axis])
        return np.broadcast_to((index == line)[:, None] if axis == 0 else (index == line)[None, :], codes.shape).copy()
    x0, y0, d = pose
    d1 = DIR_VEC[d]
    d2 = (-d1[1], d1[0])
    xs, ys = np.meshgrid(np.arange(codes.shape[0]), np.arange(codes.shape[1]), indexing="ij")
    vx, vy = xs - x0, ys - y0
    along, across = vx * d1[0] + vy * d1[1], vx * d2[0] + vy * d2[1]
    return {Place.LEFT: across < 0, Place.RIGHT: across > 0, Place.FRONT: along > 0, Place.BEHIND: along < 0}[place]


def _farthest_cells(values: Any, codes: np.ndarray, pose: tuple[int, int, int], expr: Expr | None) -> np.ndarray:
    """The cells of the objects the words fit that take the most steps to face from ``pose``, by the network's map
    of which cells can be entered."""
    from robotask.core.dynamics import pose_distances, room_geometry

    wanted = values.matching_cells(codes, expr).reshape(-1)
    geo = room_geometry(codes.shape[0])
    passable = values.passable_cells(codes).reshape(-1)[geo.front_cell]
    dist = pose_distances(geo, passable, int(geo.pose_rows(np.array(pose))))
    steps = np.full(codes.size, -1)
    facing = geo.front_cell.reshape(-1)
    for row in np.nonzero(dist >= 0)[0]:
        cell = facing[row]
        if wanted[cell] and (steps[cell] < 0 or dist[row] < steps[cell]):
            steps[cell] = dist[row]
    out = np.zeros(codes.size, dtype=bool)
    if (steps >= 0).any():
        out[steps == steps.max()] = True
    return out.reshape(codes.shape)


_MARKER = 0
"""The goal whose object marks the free cells next to the anchor in the view of a put-next-to (any goal will do:
every real object is a wall in that view)."""


def torch_mask(mask: np.ndarray):
    import torch

    return torch.from_numpy(np.asarray(mask, dtype=bool))


def sentence(text: str) -> str:
    """``text`` ending as a sentence does (a full stop added unless it has its own)."""
    return text if text[-1:] in ".?!" else f"{text}."



def perform(plan: Plan, on_step: Callable[[str], None] | None = None, honour_terminated: bool = True) -> tuple[str, str]:
    """Step the plan's environment until the plan is done; returns (status, message in words). ``status`` is
    'done', a :class:`Refusal`'s reason, or 'out-of-steps'. ``honour_terminated``: end when the environment says
    its episode terminated (BabyAI's verifier); robotask's own environment terminates on its scene's goal, which is
    not the person's request, so ``say`` and ``chat`` leave it off."""
    from robotask.core.world import describe

    base = plan.env.unwrapped
    truncated, dropped = False, None
    try:
        while not plan.done:
            action = plan.act()
            if action == Action.DONE:
                break
            if action == Action.DROP and base.carrying is None:
                return "nothing-carried", "I am not carrying anything."
            carried = base.carrying
            _, _, terminated, truncated, _ = plan.env.step(action)
            if on_step is not None:
                on_step(ACTION_WORDS[Action(action)])
            plan.observe(terminated and honour_terminated, truncated)
            if action == Action.DROP:
                dropped = carried
    except Refusal as exc:
        return exc.reason, sentence(str(exc))
    verb = plan.task.verb
    if truncated and not plan.done or (not plan.done and verb is not Verb.GO_TO):
        return "out-of-steps", "I ran out of steps."
    if verb is Verb.GO_TO:
        front = base.grid.get(*base.front_pos)
        return "done", f"I went to the {describe(front).words()}." if front is not None else "I went there."
    if verb is Verb.PICK_UP:
        return "done", f"I picked up the {describe(base.carrying).words()}." if base.carrying else "I ran out of steps."
    if verb is Verb.PUT_NEXT_TO:
        return "done", f"I put the {describe(dropped).words()} down next to it."
    return "done", f"I put the {describe(dropped).words()} down."
