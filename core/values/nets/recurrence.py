"""The value-iteration recurrence without gradients, in numpy: what acting, detecting ambiguity and evaluation run,
whichever backend read the map.

The arrays are small (poses x goals x tasks), so the cost is per operation, and numpy's, into buffers allocated
once, is a fraction of torch's. The poses are laid out along the first axis, so that the gather of neighbouring
poses copies rows; every array has the full shape, as broadcasting costs more than the copy.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import cast

import numpy as np

from robotask.core.dynamics import DIR_VEC, N_ACTIONS, room_geometry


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


SHIFTED_FROM = 2048
"""The fewest values (poses x columns) from which :func:`iterate` reads the neighbouring poses as slices rather
than a gather: a gather is one operation, the slices seven; above this size the copy costs more than the calls."""


TOLERANCE = 1e-4
"""How close to the recurrence's fixed point its values stop: a backup is a gamma-contraction, so once one moves no
value by more than ``TOLERANCE * (1 - gamma) / gamma``, no number of further backups moves any by more than
``TOLERANCE``. The last backups before the values stop changing at all change them in their last digits only, at
poses the agent cannot stand in (walls, unknown cells: forward almost never leaves them), and take as long again as
the ones that carry the goals' values across the room."""


def iterate(a: PlanArrays, backups: int) -> np.ndarray:
    """At most ``backups`` backups from the value of never picking anything up: the values (poses, B * G * T) as
    max(s + gamma * max(left, right, (1 - p) v + p ahead), pickup), stopping early once they are within
    :data:`TOLERANCE` of the fixed point. Two ways of reading the neighbouring poses, bit for bit the same values:
    the cheaper one for the arrays' size."""
    shifted = a.keep.size >= SHIFTED_FROM
    return _iterate_shifted(a, backups) if shifted else _iterate_gathered(a, backups)


def _iterate_gathered(a: PlanArrays, backups: int) -> np.ndarray:
    """:func:`iterate` with one gather of the three neighbouring poses per backup (for small arrays)."""
    s, g = a.step_reward, a.gamma
    keep, p_open = a.keep, a.p_open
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
            forward[a.toggle_rows] += _toggled(a, ahead[a.toggle_rows])
        np.maximum(left, right, out=new)
        if _finish_backup(a, v, new, forward, scratch):
            break
        v, new = new, v
    return v


def _iterate_shifted(a: PlanArrays, backups: int) -> np.ndarray:
    """:func:`iterate` with slices of the values for the neighbouring poses (for large arrays).

    The pose rows are heading-major over the interior cells (x-major), so the poses after a turn are another
    heading's block of rows, and the poses ahead the same block shifted by a row (a step along y) or by a line of
    cells (along x): slices, where a gather of the neighbouring rows is most of a large backup's cost. Where forward
    cannot leave the pose (the room's edge) p is exactly 0, so p * ahead is a zero whatever is read there (the
    shifted block wraps round to the next line of cells at some of those rows); a zero's sign never reaches the
    values (each backup ends in + s), so they are bit for bit those of the gather."""
    s, g = a.step_reward, a.gamma
    keep, p_open = a.keep, a.p_open
    rows = len(keep)
    v = np.full_like(keep, s / (1 - g))
    forward, scratch, new = np.empty_like(v), np.empty_like(v), np.empty_like(v)
    moved = np.zeros_like(v)  # p * the value of the pose ahead; rows no shift reaches stay 0
    shifts = _ahead_shifts(a.size)
    q = rows // 4  # a heading's block: 0 (right), 1 (down), 2 (left), 3 (up)
    ahead_rows = None if a.toggle_rows is None else room_geometry(a.size).neighbours[2 * rows + a.toggle_rows]
    for _ in range(backups):
        np.multiply(keep, v, out=forward)
        for here, there in shifts:
            np.multiply(p_open[here], v[there], out=moved[here])
        forward += moved
        if ahead_rows is not None:  # a toggle, then the step: one more step reward and discount
            forward[a.toggle_rows] += _toggled(a, v[ahead_rows])
        # max(left, right): headings 1 and 2 turn to 0 and 2, 1 and 3; heading 0 to 3 and 1; heading 3 to 2 and 0
        np.maximum(v[: 2 * q], v[2 * q :], out=new[q : 3 * q])
        np.maximum(v[3 * q :], v[q : 2 * q], out=new[:q])
        np.maximum(v[2 * q : 3 * q], v[:q], out=new[3 * q :])
        if _finish_backup(a, v, new, forward, scratch):
            break
        v, new = new, v
    return v


def _finish_backup(a: PlanArrays, v: np.ndarray, new: np.ndarray, forward: np.ndarray, scratch: np.ndarray) -> bool:
    """A backup's end, once ``new`` holds max(left, right) and ``forward`` the value of stepping on: ``new`` becomes
    max(s + gamma * max(new, forward), pickup), in place. Whether it moved no value by more than the contraction
    bound allows (:data:`TOLERANCE`): the values are then within it of the fixed point. A column (a layout, goal
    and task) that settles before the others keeps the values it settled at, so that its values are those of a
    recurrence over it alone, bit for bit, whatever else is in the batch (a layout's values are kept and read again
    later)."""
    np.maximum(new, forward, out=new)
    new *= a.gamma
    new += a.step_reward
    np.multiply(a.pick_scale, v, out=scratch)
    scratch += a.pick_base
    np.maximum(new, scratch, out=new)
    np.subtract(new, v, out=scratch)
    np.abs(scratch, out=scratch)
    bound = TOLERANCE * (1 - a.gamma) / a.gamma
    if scratch.max() <= bound:
        return True
    # a column that settled keeps its values: each stops where it would alone, whatever its batch (the maximum of
    # each column read from a transposed copy: along the rows of this layout it costs ten times as much)
    for column in np.flatnonzero(np.ascontiguousarray(scratch.T).max(axis=1) <= bound):
        new[:, column] = v[:, column]
    return False


@cache
def _ahead_shifts(size: int) -> tuple[tuple[slice, slice], ...]:
    """Per heading, a slice of pose rows and the same-length slice of the rows of the poses ahead of them (slot =
    x * inner + y, so a step is a shift of the heading's block by ``dx * inner + dy`` rows); the rows it leaves out
    face the room's edge."""
    inner = size - 2
    n = inner * inner
    out = []
    for d, (dx, dy) in enumerate(DIR_VEC):
        step = dx * inner + dy
        lo, hi = d * n + max(0, -step), (d + 1) * n - max(0, step)
        out.append((slice(lo, hi), slice(lo + step, hi + step)))
    return tuple(out)


def _toggled(a: PlanArrays, ahead: np.ndarray) -> np.ndarray:
    """toggle_open * (s + gamma * ahead) on the rows facing a door a toggle opens (``ahead``: the values of the poses
    ahead of those rows): the step onto it once opened."""
    return cast(np.ndarray, a.toggle_open) * (a.step_reward + a.gamma * ahead)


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
        q[a.toggle_rows, :, 2] += g * _toggled(a, near[2 * states :][a.toggle_rows])
    q[..., 3] = a.pick_base + a.pick_scale * v
    return q


def plan_every_pose(a: PlanArrays, backups: int, b: int, g: int, t: int) -> np.ndarray:
    """The values at every pose (B, poses, T, G, action) after ``backups`` backups and the last one."""
    q = action_values(a, iterate(a, backups))  # (poses, B*G*T, A)
    return q.reshape(len(q), b, g, t, N_ACTIONS).transpose(1, 0, 3, 2, 4)


__all__ = ["PlanArrays", "action_values", "iterate", "plan_arrays", "plan_every_pose"]
