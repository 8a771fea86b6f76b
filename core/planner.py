"""Exact shortest paths to pick up an object: the oracle of tests and evaluation, never used to decide."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from robotask.core.dynamics import (
    DIR_VEC,
    EMPTY,
    FIRST_OBJECT,
    FORWARD,
    LEFT,
    PICKUP,
    RIGHT,
    integer_moves,
    room_geometry,
)

Pose = tuple[int, int, int]


def shortest_pickup(
    start: Pose, blocked: set[tuple[int, int]], targets: Iterable[tuple[int, int]], *, size: int
) -> list[int] | None:
    """The shortest action sequence from ``start`` that ends by picking up an object at one of ``targets``.

    Args:
        start: agent (x, y, direction).
        blocked: cells the agent cannot enter (objects); walls are the border of the ``size`` x ``size`` grid.
        targets: cells holding objects to pick up (any one will do).
        size: grid size including the walls.

    Returns:
        The actions (ending with PICKUP), or None when no target can be reached.

    >>> shortest_pickup((1, 1, 0), {(3, 1)}, [(3, 1)], size=7)
    [2, 3]

    A breadth-first search on integer poses (x * size + y) * 4 + d: evaluation runs it for every scene it samples.
    """
    left, right, ahead = integer_moves(size)
    goal = bytearray(size * size * 4)  # poses facing a target
    for tx, ty in targets:
        for d, (dx, dy) in enumerate(DIR_VEC):
            if 0 <= tx - dx < size and 0 <= ty - dy < size:
                goal[((tx - dx) * size + ty - dy) * 4 + d] = 1
    if not any(goal):
        return None
    free = bytearray(b"\1") * (size * size)
    for bx, by in blocked:
        free[bx * size + by] = 0
    x, y, d = start
    first = (x * size + y) * 4 + d
    parent = [-1] * (size * size * 4)  # per reached pose: the pose it was reached from (itself for the start)
    via = bytearray(size * size * 4)  # and the action that reached it
    parent[first] = first
    frontier = [first]
    while frontier:
        nxt = []
        for pose in frontier:
            if goal[pose]:
                actions = [PICKUP]
                while pose != first:
                    actions.append(via[pose])
                    pose = parent[pose]
                return actions[::-1]
            cell = ahead[pose]
            forward = cell * 4 + pose % 4 if cell >= 0 and free[cell] else -1
            for succ, action in ((left[pose], LEFT), (right[pose], RIGHT), (forward, FORWARD)):
                if succ >= 0 and parent[succ] < 0:
                    parent[succ], via[succ] = pose, action
                    nxt.append(succ)
        frontier = nxt
    return None


def optimal_steps(
    start: Pose, blocked: set[tuple[int, int]], targets: Iterable[tuple[int, int]], *, size: int
) -> int | None:
    """The length of :func:`shortest_pickup`, or None when unreachable."""
    path = shortest_pickup(start, blocked, targets, size=size)
    return None if path is None else len(path)


def extended_values(
    codes: np.ndarray,
    n_goals: int,
    membership: Any,
    r_max: float,
    r_min: float,
    r_min_bar: float,
    step: float,
    gamma: float,
    first_object: int = FIRST_OBJECT,
    iterations: int = 40,
) -> np.ndarray:
    """Exact extended values of one layout by value iteration (an oracle for diagnostics and tests).

    Args:
        codes: (size, size) layout codes (:mod:`robotask.core.dynamics`: EMPTY, WALL, first_object + goal index).
        membership: (tasks, goals) Boolean array: which goals belong to which base task.

    Returns:
        (size, size, 4, tasks, goals, 4) values for every agent pose on an empty cell (other poses are NaN),
        actions left, right, forward, pickup.
    """

    member = np.asarray(membership, dtype=bool)
    size = codes.shape[0]
    n_tasks = member.shape[0]
    geo = room_geometry(size)
    flat = codes.reshape(-1)
    front = flat[geo.front_cell.reshape(-1)]  # per pose row: the code of the cell in front
    rows = np.arange(geo.poses)
    forward = np.where(geo.ahead_open.reshape(-1) & (front == EMPTY), geo.ahead, rows)
    succ = np.stack([geo.left, geo.right, forward], axis=1)  # (P, 3): left, right, forward
    facing = np.where(front >= first_object, front.astype(np.int64) - first_object, -1)
    # terminal value of picking up object o for (task, goal): r_max / r_min if o is the goal, else r_min_bar
    q_pick = np.full((geo.poses, n_tasks, n_goals), np.nan)
    sel = facing >= 0
    is_goal = np.arange(n_goals)[None, :] == facing[sel][:, None]  # (k, G)
    q_pick[sel] = np.where(is_goal[:, None, :], np.where(member, r_max, r_min)[None], r_min_bar)
    v = np.zeros((geo.poses, n_tasks, n_goals))
    for _ in range(iterations):
        q_move = step + gamma * v[succ]  # (P, 3, T, G)
        pick = np.where(np.isnan(q_pick), step + gamma * v, q_pick)
        v = np.maximum(q_move.max(axis=1), pick)
    q_move = step + gamma * v[succ]
    pick = np.where(np.isnan(q_pick), step + gamma * v, q_pick)
    q = np.concatenate([q_move.transpose(0, 2, 3, 1), pick[..., None]], axis=-1)
    out = np.full((size * size, 4, n_tasks, n_goals, 4), np.nan)
    free = flat[geo.interior] == EMPTY  # poses on objects' cells are left NaN
    for d in range(4):
        out[geo.interior[free], d] = q[d * len(geo.interior) + np.flatnonzero(free)]
    return out.reshape(size, size, 4, n_tasks, n_goals, 4)
