"""The agent's side of a request: what it sees of the room through its learned values (candidates, places) and
the one way it carries out a verb there. Every verb, for people, evaluation and the public agent alike, is acted
out by :class:`Actor`.

The actor is a generator: it yields a :class:`~robotask.core.loop.batching.ValueRequest` whenever it needs values
and an :class:`Act` whenever it takes an action; whoever drives it answers the first with values and takes the
second in the environment (``say`` and ``eval`` step robotask's room themselves, the public policy hands the action
to its caller).

How each verb gets its values from the value-iteration network:
- pick up / go to: the composed pickup values of the target; go to is done when the best action is to pick up
  (the agent faces the target), without picking it up.
- put X next to Y: first pick up X; then the recurrence is run over a view of the room in which every free cell
  next to a Y (as the learned values find Y) holds a marker object and every real object is a wall, so that the
  pickup values of the marker lead to facing such a cell; the agent drops X there instead of picking anything up.
- a place: objects outside it are shown to the network as walls (they block the way as they do, and can never be
  the target); which cells hold objects is read from the network's own map.
- a way blocked by another object: that object is fetched first (every other object shown as a wall) and put down
  where the target stays reachable.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.dynamics import (
    ACTION_WORDS,
    DIR_VEC,
    DROP,
    EMPTY,
    FIRST_OBJECT,
    PICKUP,
    WALL,
    Action,
    pose_distances,
    room_geometry,
)
from robotask.core.expr import Expr, Token, conjoin
from robotask.core.kinds import EventKind, Outcome
from robotask.core.language.task import Place, Verb
from robotask.core.loop.batching import ValueRequest, Values
from robotask.core.values import best_first, expression_tasks, named_goals, untried_best
from robotask.core.world import describe, layout_of_grid


@dataclass(frozen=True)
class Act:
    """An action the loop takes (as minigrid numbers it); the driver takes it in the environment and resumes the
    loop with nothing: the loop reads what happened from the room."""

    action: int


Step = ValueRequest | Act
"""What the loop yields: a request for values, or an action to take."""

Region = Callable[[np.ndarray], np.ndarray]
"""The cells a place admits, of the layout as it is now ((side, side) Boolean): a function, since the layout of
what the agent has seen grows as it sees more."""


def both(a: Region | None, b: Region | None) -> Region | None:
    """The cells both regions admit (None: every cell)."""
    if a is None or b is None:
        return a or b
    return lambda codes: a(codes) & b(codes)


class Environment(Protocol):
    """What the loop reads of an environment: a minigrid environment or wrapper (``unwrapped`` has the grid, the
    agent's pose and what it carries)."""

    @property
    def unwrapped(self) -> Any: ...


class RoomView(Protocol):
    """What the loop reads of a room: the whole grid of an environment (:class:`Room`), or what the agent has seen
    of it (:class:`robotask.core.loop.seen.SeenMap`)."""

    def codes(self) -> np.ndarray: ...

    def pose(self) -> tuple[int, int, int]: ...

    def carrying(self) -> ObjectDesc | None: ...

    def origin(self) -> tuple[int, int]: ...

    def frontier(self) -> np.ndarray | None: ...


class Room:
    """The loop's observation of an environment: the layout (cell codes), the agent's pose and what it holds."""

    def __init__(self, env: Environment, voc: Vocabulary) -> None:
        self.env, self.base, self.voc = env, env.unwrapped, voc

    def codes(self) -> np.ndarray:
        """The layout (side, side) uint8, from robotask's room directly or from any minigrid grid."""
        read = getattr(self.base, "codes", None)
        return read() if callable(read) else layout_of_grid(self.base.grid, self.voc)

    def pose(self) -> tuple[int, int, int]:
        return int(self.base.agent_pos[0]), int(self.base.agent_pos[1]), int(self.base.agent_dir)

    def carrying(self) -> ObjectDesc | None:
        """What the agent holds (part of its observation, as the goal buffer is)."""
        held = self.base.carrying
        return None if held is None else describe(held)

    def origin(self) -> tuple[int, int]:
        """Where the layout's cell (0, 0) is: the grid's own (0, 0)."""
        return 0, 0

    def frontier(self) -> np.ndarray | None:
        """None: the whole room is known."""
        return None


class Actor:
    """Sees through ``values`` and acts in ``room`` within a step budget, counting steps in the outcome."""

    def __init__(self, room: RoomView, values: Values, budget: int, emit: Callable[..., None]) -> None:
        self.room, self.values, self.voc, self.budget, self.emit = room, values, values.voc, budget, emit
        self._start = self._on_map(self.room.pose())
        self._cache_key: tuple[bytes, bytes] | None = None
        self._cache: dict[tuple, tuple] = {}  # candidates of the state _cache_key, by expression, steps and region
        # the map cells each object in the way was taken from (by its code): it is not put back in any of them
        self.cleared: set[tuple[int, int, int]] = set()

    # --- what the agent sees ----------------------------------------------------------------------------------

    def state(self) -> tuple[np.ndarray, np.ndarray, tuple[bytes, bytes]]:
        """The current layout, the agent's pose (1, 3) and a key naming the state (its doors and what is held
        too)."""
        codes = self.room.codes()
        pose = np.array([self.room.pose()])
        held = self.held()
        seen = self.with_doors(codes).tobytes() + (b"" if held is None else bytes([1 + held]))
        return codes, pose, (seen, pose.tobytes())

    @property
    def reads_doors(self) -> bool:
        """Whether the values read doors (a door reader) and the room draws them (what the agent has seen)."""
        return getattr(self.values, "doors", None) is not None and hasattr(self.room, "with_doors")

    def with_doors(self, view: np.ndarray) -> np.ndarray:
        """The layout the values read of ``view``: its doors drawn as doors where :attr:`reads_doors` (else the
        room's own layout, which shows doors as floor or walls)."""
        return np.asarray(self.room.with_doors(view)) if self.reads_doors else view  # type: ignore[attr-defined]

    def held(self) -> int | None:
        """The goal index of what the agent holds (None: nothing)."""
        held = self.room.carrying()
        return None if held is None else self.voc.goal_index[held]

    def _ask(self, view: np.ndarray, pose: np.ndarray, **request: Any) -> ValueRequest:
        """A value request of ``view`` as the values read it (its doors drawn, what is held said)."""
        return ValueRequest(self.values, self.with_doors(view), pose, held=self.held(), **request)

    # --- places ------------------------------------------------------------------------------------------------

    def _on_map(self, pose: tuple[int, int, int]) -> tuple[int, int, int]:
        x0, y0 = self.room.origin()
        return pose[0] + x0, pose[1] + y0, pose[2]

    def start_here(self) -> None:
        """The pose that places such as "on your left" refer to: the agent's, now (a request is given)."""
        self._start = self._on_map(self.room.pose())

    def start_pose(self) -> tuple[int, int, int]:
        """That pose, in the layout as it is now."""
        x0, y0 = self.room.origin()
        return self._start[0] - x0, self._start[1] - y0, self._start[2]

    def region(self, place: Place | None, expr: Expr | None, anchor: Expr | None = None) -> Region | None:
        """The cells a place admits (None: every cell), see :func:`place_cells`, relative to :meth:`start_pose`."""
        if place is None or place is Place.NEAREST:
            return None
        room = getattr(self.room, "start_room", None) if place.relative_to_agent else None
        if room is not None:  # BabyAI's places relative to the agent speak of the room it started in only
            moved: Callable[[], list[tuple[tuple[int, int], tuple[int, int]]]] = getattr(self.room, "moved", list)

            def start_room_cells(codes: np.ndarray) -> np.ndarray:
                cells = place_cells(self.values, codes, place, self.start_pose(), expr, anchor) & room()
                was = cells.copy()
                for now, first in moved():  # an object the agent moved is where it was (BabyAI follows objects)
                    cells[now] = was[first]
                return cells

            return start_room_cells
        return lambda codes: place_cells(self.values, codes, place, self.start_pose(), expr, anchor)

    def pinned(self, cells: np.ndarray) -> Region:
        """Cells of the layout now, followed as the layout moves (the cells an answer by place pointed at)."""
        x0, y0 = self.room.origin()

        def now(codes: np.ndarray) -> np.ndarray:
            x1, y1 = self.room.origin()
            out = np.zeros(codes.shape, dtype=bool)
            xs, ys = np.nonzero(cells)
            xs, ys = xs + x0 - x1, ys + y0 - y1
            keep = (xs >= 0) & (ys >= 0) & (xs < codes.shape[0]) & (ys < codes.shape[1])
            out[xs[keep], ys[keep]] = True
            return out

        return now

    # --- what the agent sees, continued -----------------------------------------------------------------------

    def view(self, codes: np.ndarray, region: Region | None) -> np.ndarray:
        """The layout as the network is shown it: objects outside ``region`` are walls (None: every cell)."""
        if region is None:
            return codes
        view = codes.copy()
        view[self.values.object_cells(codes) & ~region(codes)] = WALL
        return view

    def candidates(
        self, expr: Expr, left: int, region: Region | None = None
    ) -> Generator[ValueRequest, Any, list[ObjectDesc]]:
        """The goals the learned values say match ``expr``, lie in ``region`` and can be reached in ``left`` steps,
        best value first (one request per distinct state, expression, steps left and region)."""
        codes, pose, key = self.state()
        if key != self._cache_key:
            self._cache_key, self._cache = key, {}
        ask = (str(expr), left, None if region is None else region(codes).tobytes())
        if ask not in self._cache:
            self._cache[ask] = yield self._ask(
                self.view(codes, region),
                pose,
                tasks=expression_tasks(expr, self.voc),
                expr=expr,
                steps=left,
                only=named_goals(expr, self.voc),
            )
        q, mask = self._cache[ask]
        # equal values in goal order, so that the order (and the draws of a strategy that draws among candidates)
        # never hangs on float rounding
        return [self.voc.goals[g] for g in best_first(q.max(axis=-1), np.flatnonzero(mask).tolist())]

    def glimpses(self, expr: Expr, region: Region | None = None) -> bool:
        """Whether the learned map alone (no recurrence) finds an object that matches ``expr`` (in ``region``): the
        cheap first look of an agent that sees part of the room."""
        glimpsed = getattr(self.values, "glimpsed", None)
        if glimpsed is None:
            return self.sees(expr, region)
        codes = self.state()[0]
        cells = glimpsed(codes, expr)
        return bool((cells if region is None else cells & region(codes)).any())

    def can_clear(self, expr: Expr, region: Region | None = None) -> bool:
        """Whether an object in the way can be moved so that what ``expr`` fits (in ``region``) is reachable, as the
        learned values say (:meth:`_blocker`)."""
        codes, pose, _ = self.state()
        view = self._outside_walls(codes, expr, region)
        return self._blocker(codes, view, pose, expr, self.budget) is not None

    def sees(self, expr: Expr, region: Region | None = None) -> bool:
        """Whether the learned values find an object that matches ``expr`` (in ``region``), reachable or not."""
        codes = self.state()[0]
        cells = self.values.matching_cells(codes, expr)
        return bool((cells if region is None else cells & region(codes)).any())

    def cells_of(self, desc: ObjectDesc) -> np.ndarray:
        """The cells the learned values say hold an object like ``desc``."""
        return self.values.matching_cells(self.room.codes(), full_expression(desc, self.voc))

    def faced(self) -> ObjectDesc | None:
        """The object in the cell the agent faces, as its observation of the layout shows it."""
        code = int(self.room.codes()[self.front()])
        return self.voc.goals[code - FIRST_OBJECT] if code >= FIRST_OBJECT else None

    def in_doorway(self) -> bool:
        """Whether the agent stands in a door."""
        doors = getattr(self.room, "door_cells", None)
        x, y, _ = self.room.pose()
        return doors is not None and bool(doors()[x, y])

    def free_ahead(self) -> bool:
        """Whether the cell in front is floor with nothing on it (not a door)."""
        doors = getattr(self.room, "door_cells", None)
        if doors is not None and doors()[self.front()]:
            return False
        return self.can_step()

    def front(self) -> tuple[int, int]:
        """The cell in front of the agent, in the layout now."""
        x, y, d = self.room.pose()
        return x + DIR_VEC[d][0], y + DIR_VEC[d][1]

    def ahead_on_map(self) -> tuple[int, int]:
        """The cell in front of the agent, in the map's own coordinates (which do not move as the layout grows)."""
        (fx, fy), (x0, y0) = self.front(), self.room.origin()
        return fx + x0, fy + y0

    def ahead(self) -> Region:
        """The cell in front of the agent now, followed as the layout moves (:meth:`pinned`)."""
        cells = np.zeros(self.room.codes().shape, dtype=bool)
        cells[self.front()] = True
        return self.pinned(cells)

    def object_ahead(self) -> Region:
        """The object in front of the agent now, followed wherever the agent moves it later (a blocker it puts
        aside); in a room that does not follow objects, the cell in front (:meth:`ahead`)."""
        followed = getattr(self.room, "followed", None)
        if followed is None:
            return self.ahead()
        cells = followed(*self.front())
        return lambda codes: np.asarray(cells())

    def can_step(self) -> bool:
        """Whether a step forward moves the agent (floor or an open door, nothing on it)."""
        front, codes = self.front(), self.room.codes()
        return bool(codes[front] == EMPTY) and not bool(self.values.object_cells(codes)[front])

    def _near_doors(self, shape: tuple[int, ...]) -> np.ndarray:
        """The door cells and the cells next to them (where an object put down would close a doorway)."""
        doors = getattr(self.room, "door_cells", None)
        if doors is None:
            return np.zeros(shape, dtype=bool)
        cells = doors()
        return cells | _next_to(cells)

    def turns_to_drop(self, strict: bool, avoid: Region | None = None) -> list[int] | None:
        """The turns (none, left, right, or two lefts) that face the nearest cell around the agent to put something
        down in, on its map: ``strict``, one that closes no way (not next to a door, the agent not in a doorway,
        cutting nothing off: :meth:`_cutting`) and is not in ``avoid``, else any free floor that is not a door; None
        where there is none."""
        x, y, d = self.room.pose()
        codes = self.room.codes()
        objects = self.values.object_cells(codes)
        doors = getattr(self.room, "door_cells", None)
        door_cells = doors() if doors is not None else np.zeros(codes.shape, dtype=bool)
        near = self._near_doors(codes.shape)
        avoided = avoid(codes) if avoid is not None else np.zeros(codes.shape, dtype=bool)
        if strict and self.in_doorway():
            return None
        cuts = self._cutting(codes)
        for turns, heading in _around(d):
            cell = (x + DIR_VEC[heading][0], y + DIR_VEC[heading][1])
            if codes[cell] != EMPTY or objects[cell] or door_cells[cell]:
                continue
            if strict and (near[cell] or avoided[cell] or cuts(cell)):
                continue
            return turns
        return None

    def _cutting(self, codes: np.ndarray) -> Callable[[tuple[int, int]], bool]:
        """Whether an object put down in a cell would cut the agent off from cells it can reach now (free ones, or
        unknown ones where it may look) or from objects it can reach now, on what it has seen (what it reaches now
        is counted once, at the first cell asked about)."""
        objects = self.values.object_cells(codes)
        passable = (codes == EMPTY) & ~objects
        frontier = self.room.frontier()
        if frontier is not None:
            passable |= frontier
        x, y, _ = self.room.pose()
        start = np.zeros(codes.shape, dtype=bool)
        start[x, y] = True

        def reached(cells: np.ndarray) -> int:
            out = _cell_distances(cells, start) >= 0
            return int(out.sum() + (_next_to(out) & objects).sum())

        now: list[int] = []

        def cuts(cell: tuple[int, int]) -> bool:
            if not now:
                now.append(reached(passable))
            without = passable.copy()
            without[cell] = False
            return reached(without) < now[0] - 1

        return cuts

    def droppable(self, codes: np.ndarray) -> np.ndarray:
        """The cells of ``codes`` something can be put down in without closing a way: floor with nothing on it, not
        a door or next to one, not where the agent stands."""
        cells = (codes == EMPTY) & ~self.values.object_cells(codes) & ~self._near_doors(codes.shape)
        x, y, _ = self.room.pose()
        cells[x, y] = False
        return np.asarray(cells)

    # --- acting -----------------------------------------------------------------------------------------------

    def take(self, out: Outcome, action: int) -> Generator[Step, Any, None]:
        """Take one action, counting it. A step forward into a door a toggle opens (:meth:`opens_ahead`: a closed
        door, or a locked one while holding what opens it) toggles the door first, then steps if the door opened
        and showed nothing new (what it shows is read first: the way may lie elsewhere now)."""
        if action == Action.FORWARD and self.opens_ahead():
            known = getattr(self.room, "known", lambda: 0)
            before = known()
            yield Act(int(Action.TOGGLE))
            out.steps += 1
            self.emit(EventKind.STEP, ACTION_WORDS[Action.TOGGLE], action=int(Action.TOGGLE))
            if not self.enters_ahead() or out.steps >= self.budget or known() > before:
                return  # an opened door shows what is behind it: the next decision reads it before stepping in
        yield Act(int(action))
        out.steps += 1
        self.emit(EventKind.STEP, ACTION_WORDS[Action(action)], action=int(action))

    def opens_ahead(self) -> bool:
        """Whether the cell in front is a door that a toggle opens now, as the door reader reads it with what is
        held (the values' forward there is a toggle and a step); without a door reader, as the room says."""
        if not self.reads_doors:
            return self._shut_ahead()
        opens = self.values.opens_cells(self.with_doors(self.room.codes()), self.held())  # type: ignore[attr-defined]
        return bool(opens[self.front()])

    def enters_ahead(self) -> bool:
        """Whether a step forward enters the cell in front, as the map reads it (a door: the door reader); without
        a door reader, unless the room says a toggle would open it."""
        if not self.reads_doors:
            return not self._shut_ahead()
        return bool(self.values.passable_cells(self.with_doors(self.room.codes()))[self.front()])

    def _shut_ahead(self) -> bool:
        shut = getattr(self.room, "shut_ahead", None)
        return shut is not None and bool(shut())

    def reach(
        self,
        out: Outcome,
        finish: Verb,
        target: Expr,
        goal: int | None,
        region: Region | None,
        anchor: tuple[Expr | None, Region | None] | None = None,
        marks: Region | None = None,
        until: Callable[[], bool] | None = None,
    ) -> Generator[Step, Any, bool]:
        """Follow the learned values towards ``target`` (in ``region``) until ``finish`` is done: facing it (go to),
        holding an object (pick up), or, with ``anchor`` (its expression and cells), dropping what is held in a
        free cell next to it (put next to). Returns whether it was done; False: the steps ran out, or nothing the
        words fit can be reached (the loop says which).

        ``goal``: the target is that one goal in the true layout, and its action values are asked for alone (the
        thesis' loop). ``marks``: the target is facing one of these cells (a door), as the learned values of a
        marker put in each lead (``target`` aside). Where the agent comes back to a state, it takes the best action it
        has not yet taken there. ``until``: done as soon as it holds (and no object in the way is held)."""
        tried: dict[tuple[bytes, bytes], set[int]] = {}
        holding_blocker, turns, one_of_many, aside_moves, clearings = False, 0, False, 0, 0
        held, stuck = -1, 0  # the code of the object in the way held; rounds turned with nowhere to put it down
        # objects_of: the layout with the objects that could be moved out of the way; view_of: what the values are
        # asked of while going, every object the words do not fit a wall (far off, picking one up would look better
        # than going on)
        objects_of: Callable[[np.ndarray], np.ndarray]
        if marks is not None:
            view_of: Callable[[np.ndarray], np.ndarray] = lambda c: self._marks_view(c, marks(c), walls=True)  # noqa: E731
            objects_of = lambda c: self._marks_view(c, marks(c))  # noqa: E731
        elif anchor is not None:
            view_of = objects_of = self._marker_view(anchor)
        else:  # what the words fit outside the region is a wall; any other object may be moved out of the way
            objects_of = lambda c: self._outside_walls(c, target, region)  # noqa: E731
            view_of = lambda c: self._only(self.view(c, region), target)  # noqa: E731
        aim = self.marker() if anchor is not None or marks is not None else target
        while out.steps < self.budget:
            if until is not None and not holding_blocker and until():
                return True
            codes, pose, _ = self.state()
            left = self.budget - out.steps
            if marks is not None:
                aim = self._marks_aim(codes)
            if holding_blocker:
                aside = objects_of(codes)
                if not one_of_many and not self._reachable(aside, pose, aim, left):
                    one_of_many = True  # what it sees now shuts the way past other objects too: kept open past them
                if one_of_many:  # other objects are in the way too: the way is kept open past them
                    aside = np.where(
                        self.values.object_cells(aside) & ~self.values.matching_cells(aside, aim), EMPTY, aside
                    )
                aside_moves += 1
                x0, y0 = self.room.origin()
                back = [(cx - x0, cy - y0) for cx, cy, code in self.cleared if code == held]
                action, turns = self._put_aside(
                    codes, pose, left, aside.astype(np.uint8), aim, turns, aside_moves, back
                )
                if action is None:  # nowhere around, and nowhere ahead: to the nearest cell it can go down in
                    stuck += 1
                    if stuck > self.STUCK_ROUNDS:
                        return False  # turned round and round, nowhere to put it down: no way found
                    went = yield from self.reach(out, Verb.GO_TO, self.marker(), None, None, marks=self.droppable)
                    aside_moves = 2 * self.ASIDE_MOVES if went else aside_moves  # there: down at once
                    if not went:
                        yield from self.take(out, Action.LEFT)
                    continue
                yield from self.take(out, action)
                if action == Action.DROP and self.room.carrying() is None:
                    holding_blocker, aside_moves = False, 0
                    tried.clear()
                continue
            clearing = False
            if goal is not None and anchor is None:
                view = codes
                values = yield self._ask(codes, pose, goal=goal)
            else:
                view = view_of(codes)
                q, mask = yield from self._values(view, pose, aim, left)
                if not mask.any():
                    objects_in = objects_of(codes)
                    blocker = self._blocker(codes, objects_in, pose, aim, left) if anchor is None else None
                    one_of_many = False
                    if blocker is None and anchor is None:
                        blocker, one_of_many = self._first_of_blockers(codes, objects_in, pose, aim, left), True
                    if blocker is None:
                        return False
                    # the way is blocked: fetch the object in the way first (every other object shown as a wall)
                    view = np.where(self.values.object_cells(codes), WALL, codes).astype(np.uint8)
                    view[blocker] = codes[blocker]
                    q, mask = yield from self._values(view, pose, self._goal_expr(int(codes[blocker])), left)
                    clearing = True
                values = q[np.asarray(mask, dtype=bool)].max(axis=0)
            here = tried.setdefault((view.tobytes(), pose.tobytes()), set())
            action = untried_best(values, here)
            repeated = action in here
            here.add(action)
            if action == PICKUP and not clearing and goal is None and not self._faces(view, aim):
                if repeated:
                    return False  # every action was tried from here
                continue  # far from anything the words fit the values are flat: a pickup here would do nothing
            if action != PICKUP:
                yield from self.take(out, action)
            elif clearing:
                clearings += 1
                if clearings > self.MAX_CLEARINGS:
                    return False  # the objects in the way come back into it: no way found
                held = int(codes[self.front()])
                self.cleared.add((*self.ahead_on_map(), held))
                yield from self.take(out, PICKUP)
                holding_blocker = self.room.carrying() is not None
            elif anchor is not None:
                yield from self.take(out, DROP)
                return True
            elif finish is Verb.GO_TO:
                return True
            else:
                yield from self.take(out, PICKUP)
                picked = self.room.carrying()
                if picked is not None:
                    self.emit(EventKind.PICKUP, f"picked up the {picked.words()}")
                    return True
        return False

    def _outside_walls(self, codes: np.ndarray, target: Expr, region: Region | None) -> np.ndarray:
        """The layout with what ``target`` fits outside ``region`` a wall."""
        if region is None:
            return codes
        view = codes.copy()
        view[self.values.matching_cells(codes, target) & ~region(codes)] = WALL
        return view

    def _only(self, view: np.ndarray, target: Expr) -> np.ndarray:
        """``view`` with every object that ``target`` does not fit a wall (as the learned map alone reads each
        object: a lookup, no recurrence)."""
        glimpsed = getattr(self.values, "glimpsed", self.values.matching_cells)
        others = self.values.object_cells(view) & ~glimpsed(view, target)
        return np.where(others, WALL, view).astype(np.uint8) if others.any() else view

    def _faces(self, view: np.ndarray, target: Expr) -> bool:
        """Whether the agent faces a cell of ``view`` that ``target`` fits."""
        return bool(self.values.matching_cells(view, target)[self.front()])

    def _values(
        self, view: np.ndarray, pose: np.ndarray, target: Expr, left: int
    ) -> Generator[ValueRequest, Any, tuple[np.ndarray, np.ndarray]]:
        """The composed values (goal, action) of ``target`` in ``view`` and its satisfiable goals (of the goals it
        can be satisfied by alone: :func:`~robotask.core.values.algebra.named_goals`)."""
        answer = yield self._ask(
            view,
            pose,
            tasks=expression_tasks(target, self.voc),
            expr=target,
            steps=max(left, 1),
            only=named_goals(target, self.voc),
        )
        return answer

    def _marker_view(self, anchor: tuple[Expr | None, Region | None]) -> Callable[[np.ndarray], np.ndarray]:
        """The view of a put next to while carrying: a marker in every free cell next to the anchor (what ``expr``
        fits in ``region``, or with no expression the ``region``'s cells), objects walls."""
        near = self.anchor_cells(anchor)
        return lambda codes: self._with_markers(codes, self.values.object_cells(codes), near(codes))

    def anchor_cells(self, anchor: tuple[Expr | None, Region | None], taken: bool = False) -> Region:
        """The free cells next to an anchor (what ``expr`` fits in ``region``, or with no expression the
        ``region``'s cells), where something can be put next to it; ``taken``: the cells next to it that other
        objects stand in instead."""
        expr, region = anchor
        doors = getattr(self.room, "door_cells", None)

        def near_of(codes: np.ndarray) -> np.ndarray:
            if expr is None:  # the anchor is the cells themselves (a door)
                assert region is not None
                cells = region(codes)
            else:
                cells = self.values.matching_cells(codes, expr)
                cells = cells if region is None else cells & region(codes)
            objects = self.values.object_cells(codes)
            near = _next_to(cells) & ~cells
            near &= objects if taken else (codes == EMPTY) & ~objects  # the agent's own cell too: it steps off
            if doors is not None:
                near &= ~doors()  # nothing can be put down in a doorway
            return np.asarray(near)

        return near_of

    def opens_if_cleared(self, cells: Region) -> bool:
        """Whether facing one of ``cells`` is cut off by objects in what is seen, and would not be were they moved
        (as the learned values say)."""
        codes, pose, _ = self.state()
        marks = cells(codes)
        if not marks.any():
            return False
        view = self._marks_view(codes, marks)
        aim = self._marks_aim(codes)
        if self._reachable(view, pose, aim, self.budget):
            return False
        free = np.where(self.values.object_cells(view) & ~marks, EMPTY, view).astype(np.uint8)
        return self._reachable(free, pose, aim, self.budget)

    def _with_markers(self, codes: np.ndarray, objects: np.ndarray, marks: np.ndarray) -> np.ndarray:
        """The layout with every object shown as a wall and a marker object in each of the ``marks`` cells."""
        view = np.where(objects, WALL, codes).astype(np.uint8)
        view[marks] = FIRST_OBJECT + _MARKER
        return view

    def facing(self, cells: Region) -> bool:
        """Whether the agent faces one of ``cells`` (of the layout now)."""
        return bool(cells(self.room.codes())[self.front()])

    def can_face(self, cells: Region, moved: Expr | None = None) -> bool:
        """Whether the learned values find a way to face one of ``cells`` in what is seen (no object moved, or
        only those that ``moved`` fits: a key in front of its door, fetched first)."""
        codes, pose, _ = self.state()
        marks = cells(codes)
        view = self._marks_view(codes, marks)
        if moved is not None:
            view[self.values.matching_cells(codes, moved) & ~marks] = EMPTY
        return bool(marks.any()) and self._reachable(view, pose, self._marks_aim(codes), self.budget)

    def _marks_view(self, codes: np.ndarray, marks: np.ndarray, walls: bool = False) -> np.ndarray:
        """The layout with a marker object in each of the ``marks`` cells, the marker a goal no object in the layout
        is (so that every object stays what it is, and one in the way can be moved); ``walls``: every object a
        wall instead."""
        goal = self._absent_goal(codes)
        if walls:
            view = np.where(self.values.object_cells(codes), WALL, codes).astype(np.uint8)
        else:
            view = codes.copy()
            view[codes == FIRST_OBJECT + goal] = WALL  # only where every goal is in the layout
        view[marks] = FIRST_OBJECT + goal
        return view

    def _absent_goal(self, codes: np.ndarray) -> int:
        present = set(np.unique(codes).tolist())
        return next((g for g in range(len(self.voc.goals)) if FIRST_OBJECT + g not in present), _MARKER)

    def _marks_aim(self, codes: np.ndarray) -> Expr:
        return full_expression(self.voc.goals[self._absent_goal(codes)], self.voc)

    def look(self, out: Outcome, tried: dict[tuple[bytes, bytes], set[int]]) -> Generator[Step, Any, bool]:
        """One step towards the nearest place where the agent can see more: the unknown cells next to cells seen to
        be free are markers in a view where every object is a wall, and the learned values of the marker lead there
        (the agent sees a cell once it faces it). False: there is nothing left to see that the agent can reach."""
        frontier = self.room.frontier()
        if frontier is None or not frontier.any() or out.steps >= self.budget:
            return False
        glance = getattr(self.room, "best_look", None)
        action = glance() if glance is not None else None
        if action is not None:  # a turn or a step that shows unseen cells at once
            yield from self.take(out, action)
            return True
        codes, pose, _ = self.state()
        objects = self.values.object_cells(codes)
        places = [frontier]
        here = getattr(self.room, "room_here", None)
        inside = frontier & here() if here is not None else None
        if inside is not None and inside.any():  # the room it stands in first: through a door only once all is seen
            # holding something, the way to the rest of the room cannot be cleared: the rooms beyond are next
            places = [inside, frontier] if self.room.carrying() is not None else [inside]
        for cells in places:
            view = self._with_markers(codes, objects, cells)
            q, mask = yield from self._values(view, pose, self.marker(), self.budget - out.steps)
            if mask.any():
                break
        else:
            return False
        values = q[np.asarray(mask, dtype=bool)].max(axis=0)
        here = tried.setdefault((view.tobytes(), pose.tobytes()), set())
        action = untried_best(values, here)
        here.add(action)
        if action == PICKUP:  # facing an unknown cell that stays unknown: nothing to see there
            return False
        yield from self.take(out, action)
        return True

    def explore(self, out: Outcome, tried: dict[tuple[bytes, bytes], set[int]]) -> Generator[Step, Any, bool]:
        """:meth:`look`; where every place to see more from is cut off by an object, the way to the nearest is
        cleared (the object in the way fetched and put aside, :meth:`reach`) and the agent goes there. False:
        nothing left to see that it can reach."""
        if (yield from self.look(out, tried)):
            return True
        frontier = self.room.frontier()
        if frontier is None or not frontier.any() or out.steps >= self.budget or self.room.carrying() is not None:
            return False

        def unseen(codes: np.ndarray) -> np.ndarray:
            cells = self.room.frontier()
            return cells if cells is not None else np.zeros(codes.shape, dtype=bool)

        before, known = out.steps, getattr(self.room, "known", lambda: 0)
        seen = known()
        reached = yield from self.reach(
            out, Verb.GO_TO, self.marker(), None, None, marks=unseen, until=lambda: known() > seen
        )  # on until the way is clear and something new is seen: the caller reads it
        return reached and out.steps > before  # facing a cell that stays unseen shows nothing new

    def type_expression(self, kind: str) -> Expr:
        """The expression of every object of one type ("box")."""
        return Token(next(t for t, c in self.voc.token_class.items() if c == "type" and t.endswith(kind)))

    def goal_expression(self, desc: ObjectDesc) -> Expr:
        """The conjunction of every attribute of ``desc`` (one goal)."""
        return full_expression(desc, self.voc)

    def marker(self) -> Expr:
        """The expression of the marker object of the views that lead to cells rather than objects."""
        return full_expression(self.voc.goals[_MARKER], self.voc)

    def _goal_expr(self, code: int) -> Expr:
        return full_expression(self.voc.goals[code - FIRST_OBJECT], self.voc)

    def _reachable(self, view: np.ndarray, pose: np.ndarray, target: Expr, left: int) -> bool:
        named = named_goals(target, self.voc)
        only: dict[str, Any] = {} if named is None else {"goals": np.array([named])}
        if self.reads_doors:
            view, only["held"] = self.with_doors(view), [self.held()]
        return bool(self.values.candidates(view[None], pose, [target], [max(left, 1)], **only)[0][1].any())

    def _blocker(
        self, codes: np.ndarray, view: np.ndarray, pose: np.ndarray, target: Expr, left: int
    ) -> tuple[int, int] | None:
        """An object whose removal lets the agent reach what the words fit (and that it can reach itself), as the
        learned values say; None when there is none, or nothing the words fit is in view."""
        if self.room.carrying() is not None or not self.values.matching_cells(view, target).any():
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
                alone, pose, self._goal_expr(int(codes[cell])), budget
            ):
                return int(cell[0]), int(cell[1])
        return None

    def _first_of_blockers(
        self, codes: np.ndarray, view: np.ndarray, pose: np.ndarray, target: Expr, left: int
    ) -> tuple[int, int] | None:
        """Where no one object's removal opens the way but removing them all would: the object the agent can reach
        now that lies on the shortest way to what the words fit (cells counted, objects passed through), so that
        clearing them one by one opens it; None when even that way does not exist."""
        if self.room.carrying() is not None:
            return None
        wanted = self.values.matching_cells(view, target)
        objects = self.values.object_cells(view) & ~wanted
        if not wanted.any() or not objects.any():
            return None
        free = np.where(objects, EMPTY, view).astype(np.uint8)
        if not self._reachable(free, pose, target, max(left // 2, 1)):
            return None
        passable = (free == EMPTY) & ~wanted
        to_target = _cell_distances(passable, _next_to(wanted) & passable)
        walls = np.where(self.values.object_cells(codes), WALL, codes).astype(np.uint8)
        best: tuple[int, tuple[int, int]] | None = None
        for cell in zip(*np.nonzero(objects), strict=True):
            x, y = int(cell[0]), int(cell[1])
            if to_target[x, y] < 0:
                continue
            alone = walls.copy()
            alone[x, y] = codes[x, y]
            if not self._reachable(alone, pose, self._goal_expr(int(codes[x, y])), max(left // 2, 1)):
                continue
            if best is None or to_target[x, y] < best[0]:
                best = (int(to_target[x, y]), (x, y))
        return None if best is None else best[1]

    MAX_CLEARINGS = 8
    """Objects picked up out of the way in one reach, after which the way counts as not found."""
    STUCK_ROUNDS = 2
    """Times the agent, holding an object in the way, turns all round and finds no cell around or in reach to put it
    down in, after which the way counts as not found (turning again shows nothing new)."""
    ASIDE_MOVES = 8
    """Moves made looking for a cell to put an object in the way down in, after which a cell next to a door will do
    too (and, twice as many, any free cell in front)."""

    def _put_aside(
        self,
        codes: np.ndarray,
        pose: np.ndarray,
        left: int,
        view: np.ndarray,
        target: Expr,
        turns: int,
        moves: int = 0,
        back: Iterable[tuple[int, int]] = (),
    ) -> tuple[Action | None, int]:
        """Carrying an object that was in the way: drop it in a cell next to the agent where the target stays
        reachable, the one the fewest turns away (dropping in front, turning towards it the shorter way); where no
        cell around will do, step on and look again. Never in ``back``, the cells the object held was taken from (it
        was in the way there, and would be again). Returns the action and the turns made; None: after
        ``ASIDE_MOVES``, no cell around or ahead will do (the caller goes to the nearest that will)."""
        x, y, d = (int(v) for v in pose[0])
        objects = self.values.object_cells(codes)
        free = (codes == EMPTY) & ~objects
        taken = objects.copy()  # where it cannot go down
        for bx, by in back:
            if 0 <= bx < codes.shape[0] and 0 <= by < codes.shape[1]:
                taken[bx, by] = True
        relaxed = moves > self.ASIDE_MOVES
        doors = getattr(self.room, "door_cells", None)
        doorways = self._near_doors(codes.shape) if not relaxed else np.zeros(codes.shape, dtype=bool)
        if doors is not None:
            doorways |= doors()  # nothing can be put down in a door
        if moves > 2 * self.ASIDE_MOVES:
            # nowhere that keeps the way open: down in a free cell around (where it came from too: it may be the only
            # one), tried again, but never in the agent's last way out (it would pick it up again at once)
            around = [(x + DIR_VEC[h][0], y + DIR_VEC[h][1]) for _, h in _around(d)]
            for turn, heading in _around(d):
                fx, fy = x + DIR_VEC[heading][0], y + DIR_VEC[heading][1]
                if free[fx, fy] and not doorways[fx, fy] and any(free[c] for c in around if c != (fx, fy)):
                    return (Action.DROP, 0) if not turn else (Action(turn[0]), turns + 1)
        cuts = self._cutting(codes) if not relaxed else None  # after ASIDE_MOVES, a cell that cuts others off will do
        for turn, heading in _around(d):
            fx, fy = x + DIR_VEC[heading][0], y + DIR_VEC[heading][1]
            if codes[fx, fy] != EMPTY or taken[fx, fy] or doorways[fx, fy]:
                continue
            if cuts is not None and cuts((fx, fy)):
                continue
            placed = view.copy()
            placed[fx, fy] = WALL  # where it will stand: in the way like any wall
            turned = pose.copy()
            turned[0, 2] = heading
            if self._reachable(placed, turned, target, left - 1 - len(turn)):
                return (Action.DROP, 0) if not turn else (Action(turn[0]), turns + 1)
        fx, fy = x + DIR_VEC[d][0], y + DIR_VEC[d][1]
        if free[fx, fy] and not (relaxed and taken[fx, fy]):
            return Action.FORWARD, 0  # no cell around will do: move on and look again
        if relaxed and turns >= 4:
            return None, 0  # turned all round, none will do: the caller goes to the nearest cell that will
        return Action.LEFT, turns + 1

    def drop(self, out: Outcome, why: str) -> Generator[Step, Any, bool]:
        """Put down what the agent holds and say ``why``, if the step budget allows (returns whether it did)."""
        if out.steps >= self.budget:
            return False
        yield from self.take(out, DROP)
        self.emit(EventKind.DROP, why)
        return True


def full_expression(desc: ObjectDesc, voc: Vocabulary) -> Expr:
    """The conjunction of every attribute of ``desc`` (one goal)."""
    return conjoin(*[Token(t) for t in voc.full_expression_tokens(desc)])


def _around(d: int) -> tuple[tuple[list[int], int], ...]:
    """The four cells around an agent heading ``d``, the fewest turns first: the turns that face each (none, left,
    right, two lefts) and its heading."""
    left, right = int(Action.LEFT), int(Action.RIGHT)
    return (([], d), ([left], (d - 1) % 4), ([right], (d + 1) % 4), ([left, left], (d + 2) % 4))


def _cell_distances(passable: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """Cell steps (4-neighbour moves through ``passable`` cells) from each cell to the nearest of ``sources``; -1
    where none can be reached."""
    dist: np.ndarray = np.full(passable.shape, -1, dtype=np.int32)
    frontier: list[tuple[int, int]] = [(int(x), int(y)) for x, y in zip(*np.nonzero(sources), strict=True)]
    for x, y in frontier:
        dist[x, y] = 0
    head, width, height = 0, int(dist.shape[0]), int(dist.shape[-1])
    while head < len(frontier):
        x, y = frontier[head]
        head += 1
        for dx, dy in DIR_VEC:
            nx, ny = x + dx, y + dy
            if 0 <= nx < width and 0 <= ny < height and dist[nx, ny] < 0 and passable[nx, ny]:
                dist[nx, ny] = dist[x, y] + 1
                frontier.append((nx, ny))
    return dist


def _next_to(cells: np.ndarray) -> np.ndarray:
    """The cells above, below, left or right of any of ``cells`` (the border is wall, so nothing wraps)."""
    near = np.zeros_like(cells)
    for dx, dy in DIR_VEC:
        near |= np.roll(np.roll(cells, dx, axis=0), dy, axis=1)
    return near


def place_cells(
    values: Values,
    codes: np.ndarray,
    place: Place | None,
    pose: tuple[int, int, int],
    expr: Expr | None,
    anchor: Expr | None = None,
) -> np.ndarray:
    """(side, side) Boolean: the cells a place admits in the layout ``codes``, where objects are and what they are
    read from the learned values (:meth:`ValueFunctions.matching_cells`, the network's map).

    Args:
        values: the value functions serving the room.
        codes: the layout.
        place: the place (None or the nearest: every cell; the values' own choice of the nearest goal is the nearest).
        pose: the agent's pose the place refers to (when the request was given).
        expr: what the words fit (the leftmost, the farthest, ... of these).
        anchor: the anchor of "next to".
    """
    ok = np.ones(codes.shape, dtype=bool)
    if place is None or place is Place.NEAREST:
        return ok
    if place is Place.NEXT_TO:
        if anchor is None:
            raise ValueError("a place next to an object needs the object's expression")
        return _next_to(values.matching_cells(codes, anchor))
    if place is Place.CORNER:
        inner = codes.shape[0] - 2
        ok[:] = False
        for x in (1, inner):
            for y in (1, inner):
                ok[x, y] = True
        return ok
    if place.relative_to_agent:
        return relative_cells(codes.shape, place, pose)
    if expr is None:
        raise ValueError(f"the place {place.value!r} needs the expression of what the words fit")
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
    raise ValueError(f"no cells for the place {place.value!r}")


def relative_cells(shape: tuple[int, ...], place: Place, pose: tuple[int, int, int]) -> np.ndarray:
    """(side, side) Boolean: the cells on the agent's left, right, in front or behind, as seen from ``pose``."""
    x0, y0, d = pose
    d1 = DIR_VEC[d]
    d2 = (-d1[1], d1[0])
    xs, ys = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    vx, vy = xs - x0, ys - y0
    along, across = vx * d1[0] + vy * d1[1], vx * d2[0] + vy * d2[1]
    return {Place.LEFT: across < 0, Place.RIGHT: across > 0, Place.FRONT: along > 0, Place.BEHIND: along < 0}[place]


def _farthest_cells(values: Values, codes: np.ndarray, pose: tuple[int, int, int], expr: Expr) -> np.ndarray:
    """The cells of the objects the words fit that take the most steps to face from ``pose``, by the network's map
    of which cells can be entered."""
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
