"""Exact shortest paths to pick up an object: the oracle of tests and evaluation, never used to decide."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

# minigrid's direction convention: 0 right, 1 down, 2 left, 3 up.
DIR_VEC = ((1, 0), (0, 1), (-1, 0), (0, -1))
LEFT, RIGHT, FORWARD, PICKUP, DROP = range(5)

Pose = tuple[int, int, int]


def shortest_pickup(
    start: Pose, blocked: set[tuple[int, int]], targets: Iterable[tuple[int, int]], size: int = 7
) -> list[int] | None:
    """The shortest action sequence from ``start`` that ends by picking up an object at one of ``targets``.

    Args:
        start: agent (x, y, direction).
        blocked: cells the agent cannot enter (objects); walls are the border of the ``size`` x ``size`` grid.
        targets: cells holding objects to pick up (any one will do).
        size: grid size including the walls.

    Returns:
        The actions (ending with PICKUP), or None when no target can be reached.

    >>> shortest_pickup((1, 1, 0), {(3, 1)}, [(3, 1)])
    [2, 3]
    """
    targets = set(targets)
    if not targets:
        return None
    parent: dict[Pose, tuple[Pose, int] | None] = {start: None}
    queue = deque([start])
    while queue:
        pose = queue.popleft()
        x, y, d = pose
        dx, dy = DIR_VEC[d]
        if (x + dx, y + dy) in targets:
            actions = [PICKUP]
            while parent[pose] is not None:
                pose, action = parent[pose]
                actions.append(action)
            return actions[::-1]
        successors = [((x, y, (d - 1) % 4), LEFT), ((x, y, (d + 1) % 4), RIGHT)]
        nx, ny = x + dx, y + dy
        if 0 < nx < size - 1 and 0 < ny < size - 1 and (nx, ny) not in blocked:
            successors.append(((nx, ny, d), FORWARD))
        for nxt, action in successors:
            if nxt not in parent:
                parent[nxt] = (pose, action)
                queue.append(nxt)
    return None


def optimal_steps(
    start: Pose, blocked: set[tuple[int, int]], targets: Iterable[tuple[int, int]], size: int = 7
) -> int | None:
    """The length of :func:`shortest_pickup`, or None when unreachable."""
    path = shortest_pickup(start, blocked, targets, size)
    return None if path is None else len(path)
