"""Doors: a clause that names one ("open the red door", "go to a door on your left"), and the locked doors in the
way of a request.

Doors are not objects of the learned base tasks: the agent knows them from its views (their colour and whether
they are open, closed or locked, :class:`robotask.core.loop.seen.SeenMap`), and reaches one by the learned values
of a marker put in its cell (:meth:`robotask.core.loop.acting.Actor.reach` with ``marks``), as it reaches the
places it looks from.
A closed door on the way is opened by the step into it (:meth:`Actor.take`); a locked one is a wall until the agent
holds a key of its colour, which it fetches as it fetches any object (the one interaction loop's pickup).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Generator
from typing import Any

import numpy as np

from robotask.core.attributes import ObjectDesc
from robotask.core.dynamics import Action
from robotask.core.kinds import Outcome, Status
from robotask.core.language.mission import DoorClause
from robotask.core.language.task import Verb
from robotask.core.loop.acting import Actor, RoomView, Step, relative_cells
from robotask.core.world import DOOR_LOCKED, DOOR_OPEN

Fetch = Callable[[ObjectDesc], Generator[Step, Any, bool]]
"""Pick up an object like this one (the interaction loop's pickup, exploring as it needs): whether it did."""


def door_words(clause: DoorClause) -> str:
    """The door of a clause in words, e.g. ``"the red door on your left"``."""
    colour = f"{clause.colour} " if clause.colour else ""
    return f"the {colour}door" + (f" {clause.place.value}" if clause.place is not None else "")


class Doorway:
    """Carries out door clauses and opens locked doors on the way, in what ``room`` has seen."""

    MAX_BOXES = 6
    """Boxes opened to look for a key that is nowhere in sight."""
    MAX_NESTED = 3
    """Keys fetched for a locked door while fetching the key of another (a key behind a locked door behind ...);
    ways cleared with the held object put down, in one put next to a door."""

    def __init__(
        self,
        actor: Actor,
        room: RoomView,
        fetch: Fetch,
        clear: Callable[[Callable[[], bool]], Generator[Step, Any, bool]],
        free_hands: Callable[[], Generator[Step, Any, None]],
    ) -> None:
        self.actor, self.room, self.fetch, self.clear, self.free_hands = actor, room, fetch, clear, free_hands
        self._fetching: list[str] = []  # the colours of the keys being fetched, outermost first

    @property
    def sees_doors(self) -> bool:
        """Whether the room tells doors apart (what the agent sees does; robotask's own rooms have none)."""
        return hasattr(self.room, "door_cells")

    def _named(self, clause: DoorClause) -> Callable[[np.ndarray], np.ndarray]:
        """The cells of the doors seen that the clause names (by colour, and by place in the room the agent started
        in), of the layout as it is when asked."""

        def cells(codes: np.ndarray) -> np.ndarray:
            found = self._doors(clause.colour)
            if clause.place is None:
                return found
            return found & relative_cells(codes.shape, clause.place, self.actor.start_pose()) & self._room()

        return cells

    def _room(self) -> np.ndarray:
        """The room the agent started in, where places relative to it are (BabyAI's meaning)."""
        return self.room.start_room()  # type: ignore[attr-defined]

    def _doors(self, colour: str | None = None, state: int | None = None) -> np.ndarray:
        return self.room.door_cells(colour, state)  # type: ignore[attr-defined]

    def carry_out(self, out: Outcome, clause: DoorClause) -> Generator[Step, Any, None]:
        """Go to the door the clause names (exploring until one is seen, the lines of walls included), and for
        "open", toggle it open: fetching the key of its colour first where it is locked (status set)."""
        seeking = getattr(self.room, "seeking_doors", None)
        with seeking() if seeking is not None else contextlib.nullcontext():
            yield from self._carry_out(out, clause)

    def _carry_out(self, out: Outcome, clause: DoorClause) -> Generator[Step, Any, None]:
        words = door_words(clause)
        if not self.sees_doors:
            out.end(Status.NOTHING_MATCHES, f"I can't see {words} here.")
            return
        cells = self._named(clause)
        since = len(self.room.opened)  # type: ignore[attr-defined]
        cleared = [0]

        looked: dict[tuple[bytes, bytes], set[int]] = {}
        while out.steps < self.actor.budget:
            if (
                clause.verb is Verb.OPEN
                and (
                    self.room.opened_cells(since) & cells(self.actor.state()[0])  # type: ignore[attr-defined]
                ).any()
            ):
                out.end(Status.DONE, f"I opened {words}.")  # on the way: a door it opened to pass is the one
                return
            if not cells(self.actor.state()[0]).any():  # none seen yet: look further, or open the way
                if (yield from self._look_further(out, cells, looked, cleared)):
                    continue
                out.end(Status.NOTHING_MATCHES, f"I can't see {words} here.")
                return
            if clause.verb is Verb.OPEN and (yield from self._key_first(out, cells)):
                continue
            if not self.actor.facing(cells) and not (
                yield from self.actor.reach(out, Verb.GO_TO, self.actor.marker(), None, None, marks=cells)
            ):
                if out.steps < self.actor.budget and (
                    (yield from self.actor.explore(out, looked)) or (yield from self.unlock_any(out))
                ):
                    continue
                if self.room.carrying() is not None and self.actor.opens_if_cleared(cells):
                    yield from self.free_hands()  # objects in the way, moved once the hands are free
                    if self.room.carrying() is None:
                        continue
                out.end(Status.UNREACHABLE, f"I can see {words} but cannot reach it.")
                return
            if clause.verb is Verb.GO_TO:
                out.end(Status.DONE, f"I went to {words}.")
                return
            if (yield from self._open_ahead(out)):
                out.end(Status.DONE, f"I opened {words}.")
                return
            if out.status != Status.DONE:
                return  # the key could not be fetched (status set)
        out.end(Status.OUT_OF_STEPS, f"I ran out of steps before opening {words}.")

    def _look_further(
        self,
        out: Outcome,
        cells: Callable[[np.ndarray], np.ndarray],
        looked: dict[tuple[bytes, bytes], set[int]],
        cleared: list[int],
    ) -> Generator[Step, Any, bool]:
        """No door the clause names seen yet: look further, open a locked way with its key, or clear a way cut off
        by objects with the held object put down (at most :attr:`MAX_NESTED` times; ``cleared`` counts them).
        Whether to go on (one may have been seen on the last step of the way: a door opened, a doorway entered)."""
        if (yield from self.actor.explore(out, looked)) or (yield from self.unlock_any(out)):
            return True
        if cells(self.actor.state()[0]).any():
            return True
        if cleared[0] < self.MAX_NESTED and (yield from self.clear(lambda: bool(cells(self.actor.state()[0]).any()))):
            cleared[0] += 1
            return True
        return False

    def _key_first(self, out: Outcome, cells: Callable[[np.ndarray], np.ndarray]) -> Generator[Step, Any, bool]:
        """Every door the words fit is locked, of one colour, and the agent does not hold its key: fetch the key first
        (looking for it where it is not in view; where it is, only if the door can then be reached), so that the
        door is gone to once. Whether it went for it."""
        doors: dict[tuple[int, int], tuple[str, int]] = self.room.doors  # type: ignore[attr-defined]
        codes = self.actor.state()[0]
        wanted = cells(codes)
        x0, y0 = self.room.origin()
        states = {doors[x + x0, y + y0] for x, y in zip(*np.nonzero(wanted), strict=True) if (x + x0, y + y0) in doors}
        if not states or any(state != DOOR_LOCKED for _, state in states) or len({c for c, _ in states}) != 1:
            return False
        colour = next(iter(states))[0]
        openers: list[ObjectDesc] = self.room.openers(colour)  # type: ignore[attr-defined]
        if self._holds_key(colour) or not openers:
            return False
        key = self.actor.goal_expression(openers[0])
        if self.actor.sees(key) and not self.actor.can_face(cells, moved=key):
            return False  # the key seen, the door not to be reached (the key itself in the way is fetched anyway)
        return (yield from self._fetch_key(out, colour))

    def put_next_to(
        self,
        out: Outcome,
        clause: DoorClause,
        held: ObjectDesc,
        put_down: Callable[[None, Callable[[np.ndarray], np.ndarray]], Generator[Step, Any, bool]],
    ) -> Generator[Step, Any, None]:
        """Holding ``held``: put it down in a free cell next to the door the clause names (``put_down``: the loop's
        drop next to cells), exploring until one is seen (status set)."""
        words = door_words(clause)
        cells = self._named(clause)

        looked: dict[tuple[bytes, bytes], set[int]] = {}
        cleared = [0]
        while not cells(self.actor.state()[0]).any():
            if not (yield from self._look_further(out, cells, looked, cleared)):
                out.end(Status.NOTHING_MATCHES, f"I can't see {words} here.")
                return
        if (yield from put_down(None, cells)):
            out.end(Status.DONE, f"I put the {held.words()} next to {words}.")
        else:
            out.end(
                Status.OUT_OF_STEPS if out.steps >= self.actor.budget else Status.UNREACHABLE,
                "I ran out of steps."
                if out.steps >= self.actor.budget
                else f"I can't reach a free cell next to {words}.",
            )

    def _open_ahead(self, out: Outcome) -> Generator[Step, Any, bool]:
        """Toggle the door in front until it stands open (an open one is closed and opened again, as BabyAI checks
        an opening); a locked one first needs its key, fetched (False: the agent went for it, or could not)."""
        door = self.room.door_ahead()  # type: ignore[attr-defined]
        if door is None:
            return False
        colour, state = door
        if state == DOOR_LOCKED and not self._holds_key(colour):
            yield from self._fetch_key(out, colour)
            return False
        for _ in range(2 if state == DOOR_OPEN else 1):
            if out.steps >= self.actor.budget:
                return False
            yield from self.actor.take(out, Action.TOGGLE)
        after = self.room.door_ahead()  # type: ignore[attr-defined]
        return after is not None and after[1] == DOOR_OPEN

    def _holds_key(self, colour: str) -> bool:
        """Whether what the agent holds opens a locked door of ``colour``."""
        return bool(self.room.held_opens(colour))  # type: ignore[attr-defined]

    def _fetch_key(self, out: Outcome, colour: str) -> Generator[Step, Any, bool]:
        """Fetch what opens a locked door of ``colour`` (the key the door reader reads as opening it); where none is
        seen anywhere, it may be in a box: the boxes seen are opened (toggled: a box gives way to what it holds),
        nearest first, until the key shows."""
        openers: list[ObjectDesc] = self.room.openers(colour)  # type: ignore[attr-defined]
        if not openers:
            return False
        self._fetching.append(colour)
        try:
            key = openers[0]
            if (yield from self.fetch(key)):
                return True
            box = self.actor.type_expression("box")
            for _ in range(self.MAX_BOXES):
                if out.status != Status.NOTHING_MATCHES or out.steps >= self.actor.budget or not self.actor.sees(box):
                    return False
                if not (yield from self.actor.reach(out, Verb.GO_TO, box, None, None)):
                    return False
                yield from self.actor.take(out, Action.TOGGLE)
                if (yield from self.fetch(key)):
                    return True
            return False
        finally:
            self._fetching.pop()

    def use_key(self, out: Outcome) -> Generator[Step, Any, None]:
        """Holding the key of a locked door seen: open that door (the nearest, if several), so that the way through
        it stays open once the key is put down."""
        doors: dict[tuple[int, int], tuple[str, int]] = self.room.doors if self.sees_doors else {}  # type: ignore[attr-defined]
        colours = sorted({c for c, state in doors.values() if state == DOOR_LOCKED and self._holds_key(c)})
        colour = next((c for c in colours if self._doors(c, DOOR_LOCKED).any()), None)
        if colour is None:
            return
        door = lambda codes: self._doors(colour, DOOR_LOCKED)  # noqa: E731
        if self.actor.facing(door) or (
            yield from self.actor.reach(out, Verb.GO_TO, self.actor.marker(), None, None, marks=door)
        ):
            if out.steps < self.actor.budget:
                yield from self.actor.take(out, Action.TOGGLE)

    def unlock_any(self, out: Outcome) -> Generator[Step, Any, bool]:
        """Nothing left to see or reach: fetch the key of a locked door seen (whose key is not being fetched
        already), so that the way through it opens (the step into it toggles it). Whether a key was fetched."""
        if not self.sees_doors or len(self._fetching) >= self.MAX_NESTED or out.steps >= self.actor.budget:
            return False
        doors: dict[tuple[int, int], tuple[str, int]] = self.room.doors  # type: ignore[attr-defined]
        for colour in sorted({c for c, s in doors.values() if s == DOOR_LOCKED} - set(self._fetching)):
            if self._holds_key(colour):
                continue
            status, message = out.status, out.message
            door = lambda codes, colour=colour: self._doors(colour, DOOR_LOCKED)  # noqa: E731
            openers = self.room.openers(colour)  # type: ignore[attr-defined]
            key = self.actor.goal_expression(openers[0]) if openers else None
            if not self.actor.can_face(door) and not (key is not None and self.actor.can_face(door, moved=key)):
                if self.room.carrying() is not None and self.actor.opens_if_cleared(door):
                    yield from self.free_hands()  # objects in the way to the door: moved with the hands free
                if not (yield from self.actor.reach(out, Verb.GO_TO, self.actor.marker(), None, None, marks=door)):
                    continue  # an object in the way that cannot be moved, or none can be reached at all
            if (yield from self._fetch_key(out, colour)):
                return True
            if out.steps >= self.actor.budget:
                return False
            out.status, out.message = status, message
        return False
