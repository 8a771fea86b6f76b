"""The value-iteration recurrence without gradients, in numpy: what acting, detecting ambiguity and evaluation run,
whichever backend read the map.

The arrays are small (poses x goals x tasks), so the cost is per operation, and numpy's, into buffers allocated
once, is a fraction of torch's. The poses are laid out along the first axis, so that the gather of neighbouring
poses copies rows; every array has the full shape, as broadcasting costs more than the copy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from robotask.core.dynamics import N_ACTIONS, room_geometry


@dataclass(frozen=True)
class PlanArrays:
    """What the recurrence needs of a map, as (poses, B * G * T) float32 arrays."""

    size: int
    keep: np.ndarray
    """The probability that forward leaves the pose unchanged."""
    p_open: np.ndarray
    """The probability that forward enters the cell in front (0 where it is the room's edge)."""
    pick_base: np.ndarray
    pick_scale: np.ndarray
    """pickup = pick_base + pick_scale * v: its terminal reward plus, where no object is in front, a step."""
    step_reward: np.float32
    gamma: np.float32
    toggle_open: np.ndarray | None = None
    """The probability that the cell in front is a door a toggle opens (forward is then a toggle and a step: the
    pose ahead one step later), on the rows of ``toggle_rows`` only; None: no such door."""
    toggle_rows: np.ndarray | None = None
    """The poses facing such a door (few: the term is added on those rows alone)."""


def plan_arrays(
    passable_f: np.ndarray,
    stay_unless_object: np.ndarray,
    pick_terminal: np.ndarray,
    step_reward: float | np.float32,
    gamma: float,
    size: int,
    opens_f: np.ndarray | None = None,
) -> PlanArrays:
    """The recurrence's arrays of a map: ``passable_f`` and ``stay_unless_object`` (B, 1, 1, 4, interior) and
    ``pick_terminal`` (B, G, T, 4, interior), as a value-iteration network reads them; ``opens_f`` (B, 1, 1, 4,
    interior): the probability that a toggle opens the cell in front (a door, read by the door reader)."""
    shape = pick_terminal.shape
    states = shape[-2] * shape[-1]

    def rows(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(np.broadcast_to(x, shape).reshape(-1, states).T, dtype=np.float32)

    s, g = np.float32(step_reward), np.float32(gamma)
    p, stay = rows(passable_f), rows(stay_unless_object)
    ahead_open = room_geometry(size).ahead_open.astype(np.float32).reshape(-1, 1)
    toggle = None if opens_f is None else rows(opens_f) * (1 - p) * ahead_open
    keep = 1 - p if toggle is None else 1 - p - toggle
    facing = None if toggle is None else np.flatnonzero(toggle.any(axis=1))
    facing = None if facing is None or not len(facing) else facing
    return PlanArrays(
        size=size,
        keep=keep,
        # walking into a wall reaches the padding value 0
        p_open=p * ahead_open,
        # pickup = terminal + stay_unless_object * (s + g v), as one multiply and one add
        pick_base=rows(pick_terminal) + s * stay,
        pick_scale=g * stay,
        step_reward=s,
        gamma=g,
        toggle_open=None if facing is None else np.ascontiguousarray(cast(np.ndarray, toggle)[facing]),
        toggle_rows=facing,
    )


def iterate(a: PlanArrays, backups: int) -> np.ndarray:
    """``backups`` backups from the value of never picking anything up: the values (poses, B * G * T) as
    max(s + gamma * max(left, right, (1 - p) v + p ahead), pickup) with one gather of the three neighbouring poses,
    stopping early once the values no longer change (every further backup would then give them again)."""
    s, g = a.step_reward, a.gamma
    keep, p_open, pick_base, pick_scale = a.keep, a.p_open, a.pick_base, a.pick_scale
    states = len(keep)
    v = np.full_like(keep, s / (1 - g))
    near = np.empty((3 * states, keep.shape[1]), np.float32)
    left, right, ahead = near[:states], near[states : 2 * states], near[2 * states :]
    neighbours = room_geometry(a.size).neighbours
    forward, scratch, new = np.empty_like(v), np.empty_like(v), np.empty_like(v)
    for _ in range(backups):
        v.take(neighbours, axis=0, out=near)
        np.multiply(keep, v, out=forward)
        forward += np.multiply(p_open, ahead, out=scratch)
        if a.toggle_rows is not None:  # a toggle, then the step: one more step reward and discount
            forward[a.toggle_rows] += _toggled(a, ahead)
        np.maximum(left, right, out=new)
        np.maximum(new, forward, out=new)
        new *= g
        new += s
        np.multiply(pick_scale, v, out=scratch)
        scratch += pick_base
        np.maximum(new, scratch, out=new)
        if new.tobytes() == v.tobytes():  # bit-equal (the fastest test of these small arrays)
            break
        v, new = new, v
    return v


def _toggled(a: PlanArrays, ahead: np.ndarray) -> np.ndarray:
    """toggle_open * (s + gamma * ahead) on the rows facing a door a toggle opens: the step onto it once opened."""
    return cast(np.ndarray, a.toggle_open) * (a.step_reward + a.gamma * ahead[a.toggle_rows])


def action_values(a: PlanArrays, v: np.ndarray) -> np.ndarray:
    """The last backup's action values (poses, B * G * T, action) of values from :func:`iterate`."""
    s, g = a.step_reward, a.gamma
    states = len(v)
    near = v.take(room_geometry(a.size).neighbours, axis=0)
    q = np.empty((*v.shape, N_ACTIONS), np.float32)
    q[..., 0] = s + g * near[:states]
    q[..., 1] = s + g * near[states : 2 * states]
    q[..., 2] = s + g * (a.keep * v + a.p_open * near[2 * states :])
    if a.toggle_rows is not None:
        q[a.toggle_rows, :, 2] += g * _toggled(a, near[2 * states :])
    q[..., 3] = a.pick_base + a.pick_scale * v
    return q


def plan_every_pose(a: PlanArrays, backups: int, b: int, g: int, t: int) -> np.ndarray:
    """The values at every pose (B, poses, T, G, action) after ``backups`` backups and the last one."""
    q = action_values(a, iterate(a, backups))  # (poses, B*G*T, A)
    return q.reshape(len(q), b, g, t, N_ACTIONS).transpose(1, 0, 3, 2, 4)


__all__ = ["PlanArrays", "action_values", "iterate", "plan_arrays", "plan_every_pose"]
