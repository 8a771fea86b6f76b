"""What the agent has seen: a map built from its observations alone (minigrid's 7x7 egocentric ``image``, its
``direction``), in a frame anchored where it started. Cells never seen are unknown; the layout the value network
reads is the part seen so far, with every unknown cell shown as a wall (the way is known only where it was seen).

The agent's position is not part of an observation: it is kept by dead reckoning (a step forward moves it when the
cell in front was seen to be free). What it carries is: minigrid draws it in the agent's own cell of the view.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Iterator

import numpy as np

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.dynamics import DIR_VEC, EMPTY, FIRST_OBJECT, WALL, Action
from robotask.core.errors import InvalidInput
from robotask.core.world import DOOR_CLOSED, DOOR_LOCKED, DOOR_OPEN, door_code

UNSEEN = 255
"""The code of a cell never seen (never shown to the network: unknown cells are walls in the layout)."""
SHUT, LOCKED = 254, 253
"""The codes of a closed door and of a locked one in the map. The layout (:meth:`SeenMap.codes`, the map's own
geometry) shows a closed door as floor and a locked one as a wall, or as floor while what the agent holds opens it;
an open door is floor. Neither lets the agent see what lies behind it. The layout the values read draws each door as
a door (:meth:`SeenMap.with_doors`), which the value functions' door reader reads."""
RING = 2
"""Unknown cells the layout shows around everything seen: two, so that a cell never seen beyond a door in the
outermost wall seen is inside the layout's walls, where the learned values can face it."""
CANVAS = 96
"""Cells per side of the map (the agent starts in the middle): room enough for any minigrid room."""

# minigrid's object and colour indices of an observation (minigrid.core.constants)
_OBJECTS = {
    1: "empty",
    2: "wall",
    3: "floor",
    4: "door",
    5: "key",
    6: "ball",
    7: "box",
    8: "goal",
    9: "lava",
    10: "agent",
}
_COLOURS = {0: "red", 1: "green", 2: "blue", 3: "purple", 4: "yellow", 5: "grey"}


_OPAQUE = (WALL, SHUT, LOCKED)
"""What hides the cells behind it (minigrid's ``see_behind``)."""


class ObservationError(InvalidInput):
    """An observation that is not one minigrid gives (its shape, a missing key, an unknown index), named."""


def check_observation(obs: object) -> tuple[np.ndarray, int]:
    """The view (H, W, 3) and heading of a minigrid observation, or an :class:`ObservationError` naming what is
    wrong."""
    if not isinstance(obs, dict):
        raise ObservationError(
            f"an observation is a dict with 'image', 'direction' and 'mission', not {type(obs).__name__}"
        )
    missing = [k for k in ("image", "direction") if k not in obs]
    if missing:
        raise ObservationError(f"the observation has no {' and no '.join(repr(k) for k in missing)}")
    image = np.asarray(obs["image"])
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] != image.shape[1] or image.shape[0] % 2 == 0:
        raise ObservationError(
            f"the observation's image is {image.shape}, not a square odd-sided view of (object, "
            "colour, state) cells such as 7x7x3"
        )
    if not np.issubdtype(image.dtype, np.integer):
        raise ObservationError(f"the observation's image holds {image.dtype}, not integer indices")
    direction = obs["direction"]
    if isinstance(direction, bool) or not isinstance(direction, int | np.integer) or not 0 <= int(direction) < 4:
        raise ObservationError(f"the observation's direction is {direction!r}, not 0-3")
    unknown = sorted({int(v) for v in image[..., 0].ravel()} - {0, *_OBJECTS})
    if unknown:
        raise ObservationError(f"the observation's image holds unknown object indices {unknown}")
    return image, int(direction)


class SeenMap:
    """The map of what the agent has seen, and its pose, kept from its observations (the loop's Room)."""

    GLANCE = 5
    """The fewest cells never seen next to seen floor a turn to look must show (:meth:`best_look`)."""

    def __init__(self, voc: Vocabulary, unlocks: Callable[[str, ObjectDesc], bool] | None = None) -> None:
        """``unlocks(colour, held)``: whether holding ``held`` lets a toggle open a locked door of ``colour`` (the
        value functions' door reader; default: BabyAI's rule, a key of the door's colour)."""
        self.voc = voc
        self.unlocks = unlocks or (lambda colour, held: held.type == "key" and held.colour == colour)
        self.cells = np.full((CANVAS, CANVAS), UNSEEN, dtype=np.uint8)
        self.x = self.y = CANVAS // 2
        self.start = (self.x, self.y)
        """Where the agent started the episode, on the map."""
        self.d = 0
        self.held: ObjectDesc | None = None
        self.doors: dict[tuple[int, int], tuple[str, int]] = {}
        """The doors seen, by map cell: (colour, state), minigrid's states (0 open, 1 closed, 2 locked)."""
        self.doors_sought = False
        """Whether a door is what the agent looks for now (:meth:`seeking_doors`)."""
        self._crop: tuple[int, int, int] | None = None  # (x0, y0, side) of the layout, while nothing new is seen
        self._codes: np.ndarray | None = None  # the layout, until the next observation

    # --- keeping the map ----------------------------------------------------------------------------------------

    def reset(self, obs: dict) -> None:
        """Start from the first observation of an episode."""
        image, self.d = check_observation(obs)
        self.cells[:] = UNSEEN
        self.doors = {}
        self.held = None
        self.origins: dict[tuple[int, int], tuple[int, int]] = {}  # map cell now -> where the object there was first
        self.opened: list[tuple[int, int]] = []  # the doors the agent's own toggles opened, in order (map cells)
        self._carried_from: tuple[int, int] | None = None
        self.x = self.y = CANVAS // 2
        self.start = (self.x, self.y)
        self._see(image)

    def observe(self, action: int, obs: dict) -> None:
        """The observation after ``action``: the pose follows the action, then the view is read into the map."""
        image, direction = check_observation(obs)
        front = (self.x + DIR_VEC[self.d][0], self.y + DIR_VEC[self.d][1])
        if action == Action.FORWARD and self.cells[front] == EMPTY:  # free floor or an open door
            self.x, self.y = front
        before, door = self.held, self.doors.get(front)
        self.d = direction
        self._see(image)
        after = self.doors.get(front)
        if action == Action.TOGGLE and door is not None and door[1] != DOOR_OPEN and after and after[1] == DOOR_OPEN:
            self.opened.append(front)
        if action == Action.PICKUP and before is None and self.held is not None:
            self._carried_from = self.origins.pop(front, front)
        elif action == Action.DROP and before is not None and self.held is None and self._carried_from is not None:
            self.origins[front], self._carried_from = self._carried_from, None

    def followed(self, x: int, y: int) -> Callable[[], np.ndarray]:
        """The object in the layout's cell (x, y) now, followed wherever the agent moves it: a function giving the
        layout's cell it is in then ((side, side) Boolean; none while it is held)."""
        x0, y0, _ = self._bounds()
        here = (x + x0, y + y0)
        first = self.origins.get(here, here)

        def now() -> np.ndarray:
            at = [cell for cell, was in self.origins.items() if was == first]
            if (
                not at
                and first not in self.origins
                and self.cells[first] >= FIRST_OBJECT
                and self.cells[first] < LOCKED
            ):
                at = [first]  # never moved
            return self._layout_mask(at)

        return now

    def known(self) -> int:
        """How many cells of the map have been seen."""
        return int((self.cells != UNSEEN).sum())

    def moved(self) -> list[tuple[tuple[int, int], tuple[int, int]]]:
        """The objects the agent has moved: (the layout's cell it is in now, the layout's cell it was first seen
        in); cells outside the layout dropped."""
        x0, y0, side = self._bounds()

        def inside(x: int, y: int) -> bool:
            return 0 <= x - x0 < side and 0 <= y - y0 < side

        return [
            ((nx - x0, ny - y0), (ox - x0, oy - y0))
            for (nx, ny), (ox, oy) in self.origins.items()
            if inside(nx, ny) and inside(ox, oy)
        ]

    def _see(self, image: np.ndarray) -> None:
        self._codes = None  # what is held, the doors and the cells may change
        size = image.shape[0]
        half = size // 2
        dx, dy = DIR_VEC[self.d]
        rx, ry = -dy, dx  # the agent's right
        before = self.cells.copy()
        for vx in range(size):
            for vy in range(size):
                kind = int(image[vx, vy, 0])
                if kind == 0:
                    continue  # not seen from here
                ahead, right = size - 1 - vy, vx - half
                x, y = self.x + dx * ahead + rx * right, self.y + dy * ahead + ry * right
                if not (0 <= x < CANVAS and 0 <= y < CANVAS):
                    continue
                if (vx, vy) == (half, size - 1):  # the agent's own cell shows what it carries
                    self.held = self._object(image[vx, vy]) if kind in (5, 6, 7) else None
                    self.cells[x, y] = EMPTY
                    continue
                self.cells[x, y] = self._code(image[vx, vy])
                if kind == 4:
                    self.doors[x, y] = (_COLOURS.get(int(image[vx, vy, 1]), ""), int(image[vx, vy, 2]))
                else:
                    self.doors.pop((x, y), None)
        if not np.array_equal(before, self.cells):
            self._crop = None

    def _object(self, cell: np.ndarray) -> ObjectDesc:
        kind, colour = _OBJECTS[int(cell[0])], _COLOURS.get(int(cell[1]))
        desc = ObjectDesc(kind, colour or "")
        if desc not in self.voc.goal_index:
            raise ObservationError(f"a {colour} {kind} is not an object of the {self.voc.world}-attribute world")
        return desc

    def _code(self, cell: np.ndarray) -> int:
        kind = _OBJECTS[int(cell[0])]
        if kind in ("empty", "floor", "agent"):
            return EMPTY
        if kind == "wall":
            return WALL
        if kind in ("key", "ball", "box"):
            return FIRST_OBJECT + self.voc.goal_index[self._object(cell)]
        if kind == "door":
            return {DOOR_OPEN: EMPTY, DOOR_CLOSED: SHUT, DOOR_LOCKED: LOCKED}.get(int(cell[2]), SHUT)
        raise ObservationError(
            f"the view holds a {kind}: robotask plays rooms and mazes of boxes, balls, keys and doors"
        )

    # --- what the loop reads (a Room) ---------------------------------------------------------------------------

    def _bounds(self) -> tuple[int, int, int]:
        """(x0, y0, side): the square of the map the layout shows: everything seen, with a ring of unknown cells."""
        if self._crop is None:
            xs, ys = np.nonzero(self.cells != UNSEEN)
            x0, x1 = int(xs.min()) - RING, int(xs.max()) + RING
            y0, y1 = int(ys.min()) - RING, int(ys.max()) + RING
            side = max(x1 - x0, y1 - y0) + 1
            self._crop = (x0, y0, side)
        return self._crop

    def origin(self) -> tuple[int, int]:
        """Where the layout's cell (0, 0) lies in the map (it moves as more is seen)."""
        x0, y0, _ = self._bounds()
        return x0, y0

    def codes(self) -> np.ndarray:
        """The layout (side, side) of what was seen: unknown cells are walls (read-only: the same array until the
        next observation)."""
        if self._codes is None:
            self._codes = self._layout()
            self._codes.setflags(write=False)
        return self._codes

    def _layout(self) -> np.ndarray:
        x0, y0, side = self._bounds()
        out = np.full((side, side), WALL, dtype=np.uint8)
        part = self.cells[x0 : x0 + side, y0 : y0 + side]
        out[: part.shape[0], : part.shape[1]] = np.where((part == UNSEEN) | (part == LOCKED), WALL, part)
        out[out == SHUT] = EMPTY
        out[self._layout_mask(self._unlockable())] = EMPTY
        return out

    def _layout_mask(self, cells: Iterable[tuple[int, int]]) -> np.ndarray:
        """(side, side) Boolean: the layout's cells of these map cells (those outside the layout left out)."""
        x0, y0, side = self._bounds()
        out = np.zeros((side, side), dtype=bool)
        for x, y in cells:
            if 0 <= x - x0 < side and 0 <= y - y0 < side:
                out[x - x0, y - y0] = True
        return out

    def held_opens(self, colour: str) -> bool:
        """Whether what the agent holds opens a locked door of ``colour`` (:attr:`unlocks`)."""
        return self.held is not None and self.unlocks(colour, self.held)

    def openers(self, colour: str) -> list[ObjectDesc]:
        """The objects whose holding opens a locked door of ``colour`` (:attr:`unlocks`)."""
        return [g for g in self.voc.goals if self.unlocks(colour, g)]

    def _unlockable(self) -> list[tuple[int, int]]:
        """The map cells of the locked doors what the agent holds opens."""
        return [xy for xy, (colour, state) in self.doors.items() if state == DOOR_LOCKED and self.held_opens(colour)]

    # --- doors ----------------------------------------------------------------------------------------------------

    def shut_ahead(self) -> bool:
        """Whether the cell in front is a door that a toggle opens now (closed, or locked and what the agent holds
        opens it): the layout shows it as floor, so a step forward toggles it first."""
        fx, fy = self.x + DIR_VEC[self.d][0], self.y + DIR_VEC[self.d][1]
        door = self.doors.get((fx, fy))
        if door is None or door[1] == DOOR_OPEN:
            return False
        return door[1] == DOOR_CLOSED or self.held_opens(door[0])

    def with_doors(self, view: np.ndarray) -> np.ndarray:
        """``view`` (a layout of :meth:`codes`, perhaps with cells changed) with every door seen drawn as a door of
        its colour and state where the view still shows what :meth:`codes` shows there: the layout the value
        network reads, whose door reader says what a step and a toggle do there."""
        codes = self.codes()
        x0, y0, side = self._bounds()
        out = view
        for (x, y), (colour, state) in self.doors.items():
            lx, ly = x - x0, y - y0
            if 0 <= lx < side and 0 <= ly < side and view[lx, ly] == codes[lx, ly]:
                if out is view:
                    out = view.copy()
                out[lx, ly] = door_code(self.voc.world, colour, state)
        return out

    def door_cells(self, colour: str | None = None, state: int | None = None) -> np.ndarray:
        """(side, side) Boolean: the layout's cells of the doors seen (of ``colour`` and ``state``, if given)."""
        return self._layout_mask(
            xy for xy, (c, s) in self.doors.items() if (colour is None or c == colour) and (state is None or s == state)
        )

    def start_room(self) -> np.ndarray:
        """(side, side) Boolean: the room the agent started in, walls and doors included (BabyAI's places, "on your
        left", speak of that room only): the cells reached from the start without passing a wall or a door, the cells
        never seen next to them, and the walls and doors around them."""
        inside = self._room_of(*self.start)
        return inside | _beside(inside)

    def room_here(self) -> np.ndarray:
        """(side, side) Boolean: the room the agent stands in (the cells reached without passing a wall or a door,
        and the cells never seen next to them); in a doorway, nothing."""
        return self._room_of(self.x, self.y)

    def _room_of(self, sx: int, sy: int) -> np.ndarray:
        """The cells of the layout reached from the map cell (sx, sy) without passing a wall or a door."""
        x0, y0, side = self._bounds()
        cells = self.cells[x0 : x0 + side, y0 : y0 + side]
        open_ = np.zeros((side, side), dtype=bool)
        open_[: cells.shape[0], : cells.shape[1]] = cells != WALL
        for x, y in self.doors:  # open, closed or locked: a door ends a room
            if 0 <= x - x0 < side and 0 <= y - y0 < side:
                open_[x - x0, y - y0] = False
        unknown = np.ones((side, side), dtype=bool)
        unknown[: cells.shape[0], : cells.shape[1]] = cells == UNSEEN
        inside = np.zeros_like(open_)
        todo = [(sx - x0, sy - y0)]
        while todo:
            x, y = todo.pop()
            if not (0 <= x < side and 0 <= y < side) or inside[x, y] or not open_[x, y]:
                continue
            inside[x, y] = True
            if not unknown[x, y]:  # a cell never seen belongs to the room, but the room is not known beyond it
                todo.extend(((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)))
        return inside

    def opened_cells(self, since: int) -> np.ndarray:
        """(side, side) Boolean: the layout's doors the agent's toggles opened, from the ``since``-th on."""
        return self._layout_mask(self.opened[since:])

    def door_ahead(self) -> tuple[str, int] | None:
        """The door in the cell in front (its colour and state), or None."""
        return self.doors.get((self.x + DIR_VEC[self.d][0], self.y + DIR_VEC[self.d][1]))

    def frontier(self) -> np.ndarray:
        """(side, side) Boolean: the unknown cells of the layout next to a cell seen to be free (where to look)."""
        x0, y0, side = self._bounds()
        out = np.zeros((side, side), dtype=bool)
        part = self._frontier_cells()[x0 : x0 + side, y0 : y0 + side]
        out[: part.shape[0], : part.shape[1]] = part
        return out

    def revealed(self, x: int, y: int, d: int, near: np.ndarray | None = None, size: int = 7) -> tuple[int, int]:
        """How many cells never seen next to a cell seen to be free (inside the room for sure), and how many cells
        never seen at all, the view from the map pose (x, y, d) would show, with minigrid's own rule of what hides
        what (walls hide what is behind them; a cell never seen is taken to hide nothing)."""
        half = size // 2
        dx, dy = DIR_VEC[d]
        rx, ry = -dy, dx
        view = np.full((size, size), UNSEEN, dtype=np.int16)  # [vx, vy], the agent at (half, size - 1)
        frontier = np.zeros((size, size), dtype=np.int8)
        near = self._frontier_cells() if near is None else near
        for vx in range(size):
            for vy in range(size):
                ahead, right = size - 1 - vy, vx - half
                cx, cy = x + dx * ahead + rx * right, y + dy * ahead + ry * right
                if 0 <= cx < CANVAS and 0 <= cy < CANVAS:
                    view[vx, vy] = self.cells[cx, cy]
                    frontier[vx, vy] = near[cx, cy]
        seen = np.zeros((size, size), dtype=bool)
        seen[half, size - 1] = True
        for j in range(size - 1, -1, -1):
            for i in range(size - 1):
                if seen[i, j] and view[i, j] not in _OPAQUE:
                    seen[i + 1, j] = True
                    if j > 0:
                        seen[i + 1, j - 1] = seen[i, j - 1] = True
            for i in range(size - 1, 0, -1):
                if seen[i, j] and view[i, j] not in _OPAQUE:
                    seen[i - 1, j] = True
                    if j > 0:
                        seen[i - 1, j - 1] = seen[i, j - 1] = True
        return int((seen & (frontier == 1)).sum()), int((seen & (view == UNSEEN)).sum())

    def _frontier_cells(self) -> np.ndarray:
        """(CANVAS, CANVAS) Boolean: the cells never seen next to a cell seen to be free; where there are none, the
        cells never seen next to an object (a door behind a box: seen by turning, reached by moving the box)."""
        free = (self.cells == EMPTY) | (self.cells == SHUT)
        for x, y in self._unlockable():
            free[x, y] = True
        unseen = self.cells == UNSEEN
        near = _beside(free) & unseen
        if near.any():
            inside = near if self.doors_sought else near & ~self._in_wall_lines(near)
            return inside if inside.any() else near
        objects = (self.cells >= FIRST_OBJECT) & (self.cells < LOCKED)  # not a door, not unseen
        return _beside(objects) & unseen

    @contextlib.contextmanager
    def seeking_doors(self) -> Iterator[None]:
        """While a door is what the agent looks for, the cells in lines of walls are places to look like any other
        (:meth:`_in_wall_lines`: that is where doors are)."""
        before, self.doors_sought = self.doors_sought, True
        try:
            yield
        finally:
            self.doors_sought = before

    def _in_wall_lines(self, cells: np.ndarray) -> np.ndarray:
        """(CANVAS, CANVAS) Boolean: those of ``cells`` (cells never seen) in a line of cells seen to be wall or door:
        between two of them in a row or a column, or beyond two of them. Such a cell is a wall or a door, never where
        an object stands: where the agent looks for an object, it is looked at once nothing else is left to see."""
        line = (self.cells == WALL) | (self.cells == SHUT) | (self.cells == LOCKED)
        for x, y in self.doors:
            line[x, y] = True
        inline = np.zeros_like(line)
        for lines, out in ((line, inline), (line.T, inline.T)):  # along x, then along y (the map's edge: never seen)
            before, after = lines[1:-3], lines[3:-1]
            out[2:-2] |= (before & after) | (before & lines[:-4]) | (after & lines[4:])
        return inline & cells

    def best_look(self) -> int | None:
        """The action (left, right or forward onto a free cell) whose next view shows the most cells never seen;
        None when none shows any. A turn is a glance aside: it is taken only where it shows at least
        :attr:`GLANCE` cells never seen next to seen floor, or every one there is, or, where no door has been seen
        (a room, and nothing beyond it), half of them."""
        x, y, d = self.x, self.y, self.d
        options = [(Action.LEFT, x, y, (d - 1) % 4), (Action.RIGHT, x, y, (d + 1) % 4)]
        fx, fy = x + DIR_VEC[d][0], y + DIR_VEC[d][1]
        if self.cells[fx, fy] == EMPTY:
            options.append((Action.FORWARD, fx, fy, d))
        # the most unseen cells surely inside the room first, then the most unseen cells at all
        near = self._frontier_cells()  # once for every option
        unseen = int(near.sum())  # a door seen: there is more beyond it than these cells
        worth = min(self.GLANCE, unseen if self.doors else (unseen + 1) // 2)
        gains = [(*self.revealed(px, py, pd, near), -i, int(a)) for i, (a, px, py, pd) in enumerate(options)]
        # a glance that shows a few cells is most often turned back from at once: two steps for little (mazes)
        gains = [g for g in gains if g[3] == Action.FORWARD or g[0] >= worth]
        if not gains:
            return None
        gain, _, _, action = max(gains)
        return action if gain > 0 else None

    def pose(self) -> tuple[int, int, int]:
        x0, y0 = self.origin()
        return self.x - x0, self.y - y0, self.d

    def carrying(self) -> ObjectDesc | None:
        return self.held


def _beside(cells: np.ndarray) -> np.ndarray:
    """The cells above, below, left or right of any of ``cells`` (nothing wraps round the edges)."""
    near = np.zeros_like(cells)
    near[1:, :] |= cells[:-1, :]
    near[:-1, :] |= cells[1:, :]
    near[:, 1:] |= cells[:, :-1]
    near[:, :-1] |= cells[:, 1:]
    return near
