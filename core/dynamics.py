"""Actions, poses and the batched step of the pickup world: the one copy of grid movement.

A pose is (x, y, heading) with minigrid's headings 0 right, 1 down, 2 left, 3 up. A room of side ``size`` (walls
included) has its agent poses on the interior cells; they are numbered heading-major over the interior
(:meth:`RoomGeometry.pose_rows`), which is the row order of every value recurrence.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from functools import cache
from typing import Any

import numpy as np

DIR_VEC = ((1, 0), (0, 1), (-1, 0), (0, -1))


class Action(IntEnum):
    """minigrid's actions (``MiniGridEnv.Actions``), by the same numbers."""

    LEFT = 0
    RIGHT = 1
    FORWARD = 2
    PICKUP = 3
    DROP = 4
    TOGGLE = 5
    DONE = 6


ACTION_WORDS = {
    Action.LEFT: "left",
    Action.RIGHT: "right",
    Action.FORWARD: "forward",
    Action.PICKUP: "pickup",
    Action.DROP: "drop",
    Action.TOGGLE: "toggle",
}
"""The word of each action a move line shows (the keys of ``cli.render.MOVES``)."""

LEFT, RIGHT, FORWARD, PICKUP, DROP = range(5)
N_ACTIONS = 4
"""left, right, forward, pickup: drop is used only by the scripted correction step."""
# Cell codes of the compact layout: 0 empty floor, 1 wall, 2 + goal index for an object.
EMPTY, WALL, FIRST_OBJECT = 0, 1, 2


@dataclass(frozen=True, eq=False)
class RoomGeometry:
    """The poses of a room of side ``size`` (walls included) and what the actions do to them."""

    size: int
    interior: np.ndarray
    """(n,) the interior cells, x * size + y."""
    front_cell: np.ndarray
    """(4, n) per heading and interior cell: the grid cell in front."""
    neighbours: np.ndarray
    """(3 * 4n,) the pose rows after left, after right and after forward (forward into a wall: the pose itself;
    ``ahead_open`` marks where forward can lead anywhere)."""
    ahead_open: np.ndarray
    """(4, n) whether the cell in front is inside the room."""

    @property
    def poses(self) -> int:
        return 4 * len(self.interior)

    @property
    def left(self) -> np.ndarray:
        """(4n,) the pose row after LEFT."""
        return self.neighbours[: self.poses]

    @property
    def right(self) -> np.ndarray:
        """(4n,) the pose row after RIGHT."""
        return self.neighbours[self.poses : 2 * self.poses]

    @property
    def ahead(self) -> np.ndarray:
        """(4n,) the pose row one cell ahead (the pose itself where that cell is outside the room)."""
        return self.neighbours[2 * self.poses :]

    def pose_rows(self, pose: Any) -> Any:
        """The rows of poses (..., 3) (numpy or torch) among the flattened (heading, interior cell) poses."""
        inner = self.size - 2
        return pose[..., 2] * (inner * inner) + (pose[..., 0] - 1) * inner + pose[..., 1] - 1


@cache
def room_geometry(size: int) -> RoomGeometry:
    """The geometry of a room of side ``size`` (walls included), built once per size."""
    inner = size - 2
    interior = np.array([x * size + y for x in range(1, size - 1) for y in range(1, size - 1)], dtype=np.int64)
    n = len(interior)
    slot_of = {int(c): i for i, c in enumerate(interior)}
    front_cell = np.zeros((4, n), dtype=np.int64)
    front_slot = np.full((4, n), n, dtype=np.int64)
    for d, (dx, dy) in enumerate(DIR_VEC):
        ahead = interior + dx * size + dy
        front_cell[d] = ahead
        front_slot[d] = [slot_of.get(int(a), n) for a in ahead]
    heading, slot = np.repeat(np.arange(4), n), np.tile(np.arange(n), 4)
    open_ = front_slot.flatten() < n
    ahead_row = np.where(open_, heading * n + np.minimum(front_slot.flatten(), n - 1), heading * n + slot)
    neighbours = np.concatenate([(heading - 1) % 4 * n + slot, (heading + 1) % 4 * n + slot, ahead_row])
    assert inner * inner == n
    return RoomGeometry(size, interior, front_cell, neighbours, open_.reshape(4, n))


def step_layouts(codes: np.ndarray, pose: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The world's dynamics on a batch: layouts (B, size, size) (or flattened), poses (B, 3) and actions (B,) ->
    (next poses (B, 3), goal index picked up or -1). A pickup ends the episode; the layout itself never changes."""
    size = codes.shape[1] if codes.ndim == 3 else side_of(codes.shape[-1])
    codes = codes.reshape(len(codes), size, size)
    pos, direction = pose[:, :2], pose[:, 2]
    front = pos + np.array(DIR_VEC)[direction]
    cell = codes[np.arange(len(codes)), front[:, 0], front[:, 1]]
    new_dir = np.where(actions == LEFT, (direction - 1) % 4, np.where(actions == RIGHT, (direction + 1) % 4, direction))
    move = (actions == FORWARD) & (cell == EMPTY)
    new_pos = np.where(move[:, None], front, pos)
    picked = np.where((actions == PICKUP) & (cell >= FIRST_OBJECT), cell.astype(np.int64) - FIRST_OBJECT, -1)
    return np.concatenate([new_pos, new_dir[:, None]], axis=1), picked


def side_of(cells: int) -> int:
    """The side of a square room of ``cells`` cells (walls included)."""
    side = int(round(cells**0.5))
    if side * side != cells:
        raise ValueError(f"{cells} cells are not a square room")
    return side


@cache
def integer_moves(size: int) -> tuple[list[int], list[int], list[int]]:
    """Per integer pose (x * size + y) * 4 + d of every cell: the pose after LEFT, after RIGHT, and the cell ahead
    (-1: a wall), for searches that run in plain Python."""
    left, right, ahead = [], [], []
    for x in range(size):
        for y in range(size):
            for d in range(4):
                base = (x * size + y) * 4
                left.append(base + (d - 1) % 4)
                right.append(base + (d + 1) % 4)
                nx, ny = x + DIR_VEC[d][0], y + DIR_VEC[d][1]
                ahead.append(nx * size + ny if 0 < nx < size - 1 and 0 < ny < size - 1 else -1)
    return left, right, ahead


def pose_distances(
    geometry: RoomGeometry, passable_front: np.ndarray, start_row: int, limit: int | None = None
) -> np.ndarray:
    """(4n,) the fewest actions from pose row ``start_row`` to each pose (-1: not within ``limit`` actions, or not
    at all), where ``passable_front`` (4, n) Boolean says whether the cell in front of each pose can be entered."""
    n4 = geometry.poses
    left, right, ahead = geometry.left, geometry.right, geometry.ahead
    can_go = (passable_front & geometry.ahead_open).reshape(-1)
    dist = np.full(n4, -1, dtype=np.int64)
    dist[start_row] = 0
    frontier = np.zeros(n4, dtype=bool)
    frontier[start_row] = True
    depth = 0
    while limit is None or depth < limit:
        nxt = np.zeros(n4, dtype=bool)
        nxt[left[frontier]] = True
        nxt[right[frontier]] = True
        nxt[ahead[frontier & can_go]] = True
        nxt &= dist < 0
        if not nxt.any():
            break
        depth += 1
        dist[nxt] = depth
        frontier = nxt
    return dist


def reachable_rows(geometry: RoomGeometry, passable_front: np.ndarray, start_row: int, moves: int) -> np.ndarray:
    """(4n,) Boolean: the poses reachable from pose row ``start_row`` in at most ``moves`` actions (see
    :func:`pose_distances`)."""
    return pose_distances(geometry, passable_front, start_row, moves) >= 0
