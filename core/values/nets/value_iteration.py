"""The value-iteration network: a learned map of the room and a Bellman recurrence over its every pose."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from functools import cache
from typing import Any, cast

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from robotask.core.dynamics import room_geometry, side_of
from robotask.core.spec import WorldSpec
from robotask.core.values.nets.config import NetworkConfig
from robotask.core.values.nets.recurrence import PlanArrays, iterate, plan_arrays, plan_every_pose
from robotask.core.values.nets.value_iteration_arrays import door_map
from robotask.core.world import tile_table


@dataclass(frozen=True)
class PlanMap:
    """The map a value-iteration network reads from layouts' cell features: what its recurrence backs up, and the
    map itself, which training's loss compares with what transitions show."""

    size: int
    """The side of the room, walls included."""
    passable_f: torch.Tensor
    """(B, 1, 1, 4, interior) the probability that the cell in front of each pose can be entered."""
    stay_unless_object: torch.Tensor
    """(B, 1, 1, 4, interior) the probability that no object is in front (a pickup then changes nothing)."""
    pick_terminal: torch.Tensor
    """(B, G, T, 4, interior) the expected terminal reward of a pickup at each pose."""
    passable_logit: torch.Tensor
    """(B, cells) per cell: the logit that it can be entered."""
    holds_logit: torch.Tensor
    """(B, cells) per cell: the logit that it holds an object."""
    reward: torch.Tensor
    """(B, G, T, cells) per cell: the terminal reward of picking up its object, per goal and task."""

    def detached(self) -> PlanMap:
        """The same map cut from the autograd graph."""
        return replace(self, **{f.name: getattr(self, f.name).detach() for f in fields(self) if f.name != "size"})


def default_tiles(world: str, tile_size: int) -> torch.Tensor:
    """Every tile of ``world`` (codes, t, t, 3) uint8, as training reads layouts through them."""
    return torch.as_tensor(tile_table(world, tile_size))


@cache
def _room(size: int) -> dict[str, torch.Tensor]:
    """The room geometry of side ``size`` as tensors: the cell in front of each pose (4, n), the pose rows (4n,)
    after left, right and forward, and where forward can lead anywhere (4, n) as floats."""
    geo = room_geometry(size)
    with torch.inference_mode(False):  # cached: usable in training too, whoever asked first
        return {
            "front_cell": torch.from_numpy(geo.front_cell),
            "left": torch.from_numpy(geo.left),
            "right": torch.from_numpy(geo.right),
            "ahead": torch.from_numpy(geo.ahead),
            "ahead_open": torch.from_numpy(geo.ahead_open.astype(np.float32)),
        }


class ValueIterationNet(nn.Module):
    """Q[task, goal, action] from the RGB frame by a value-iteration network: the per-cell encoder reads a map from
    the frame (how passable each cell is, whether it holds an object, and the terminal reward of picking that object
    up for each task and goal), and a Bellman recurrence over every pose of the room turns it into values. The map
    and the step reward are learned; the recurrence only knows what the four actions do to a pose (turn, move to the
    cell in front, pick up what is in front). Nothing in it is tied to a room's size: the same weights serve any
    room, the recurrence running as many steps as the world's step budget.

    The agent stands on floor, so its own cell is read as the floor tile: the map of a layout is then exactly the
    same from every pose, and one recurrence gives the values of all of them (training reads the next states'
    values from it; acting in an unchanged room needs no second recurrence)."""

    def __init__(self, config: NetworkConfig, n_tasks: int, n_goals: int) -> None:
        super().__init__()
        self.config, self.n_tasks, self.n_goals, self.gamma = config, n_tasks, n_goals, config.gamma
        t, f = config.tile_size, config.cell_features
        self.cell = nn.Sequential(
            nn.Conv2d(3, config.cell_channels, t, stride=t), nn.ReLU(), nn.Conv2d(config.cell_channels, f, 1), nn.ReLU()
        )
        self.passable = nn.Linear(f, 1)
        self.holds_object = nn.Linear(f, 1)
        # the terminal reward of picking up each cell's object, per goal and task: a linear read-out of the cell
        self.reward_maps = nn.Parameter(torch.randn(n_goals, n_tasks, f) * 0.01)
        self.reward_bias = nn.Parameter(torch.zeros(n_goals, n_tasks))
        self.step_reward = nn.Parameter(torch.zeros(()))
        self.register_buffer("floor_tile", torch.as_tensor(tile_table("two", t)[0]), persistent=False)

    @staticmethod
    def refusal(trained: WorldSpec, spec: WorldSpec) -> str | None:
        """None: the recurrence plans over any room and runs as far as the step budget asks."""
        return None

    # --- the encoder ------------------------------------------------------------------------------------------

    def cell_features_of_frames(self, frames: torch.Tensor) -> torch.Tensor:
        """(B, H, W, 3) uint8 frames -> (B, side * side, F), cells ordered x * side + y."""
        # kernel = stride = tile: the first conv is one matrix product over each cell's pixels (the same function
        # as the conv, several times faster on small batches)
        t, b = self.config.tile_size, len(frames)
        side = frames.shape[1] // t
        patches = frames.reshape(b, side, t, side, t, 3).permute(0, 3, 1, 5, 2, 4)  # (B, x, y, 3, t, t)
        conv, pointwise = cast(nn.Conv2d, self.cell[0]), cast(nn.Conv2d, self.cell[2])
        x = patches.reshape(b * side * side, -1).float() / 255.0
        h = torch.relu(F.linear(x, conv.weight.flatten(1), conv.bias))
        feats = torch.relu(F.linear(h, pointwise.weight.flatten(1), pointwise.bias))
        return feats.view(b, side * side, -1)

    def cell_features_of_tiles(self, tiles: torch.Tensor) -> torch.Tensor:
        """The same encoder on single tiles (N, t, t, 3) -> (N, F): a frame's cell features are its tiles'."""
        return self.cell(tiles.permute(0, 3, 1, 2).float() / 255.0).flatten(1)

    def without_agent(self, cells: torch.Tensor, pose: torch.Tensor, floor: torch.Tensor | None = None) -> torch.Tensor:
        """Cell features (B, cells, F) of frames with the agent's cell read as the floor it stands on (``floor``:
        the floor tile's features, where the caller has them)."""
        if floor is None:
            floor = self.cell_features_of_tiles(cast(torch.Tensor, self.floor_tile)[None])[0]
        side = side_of(cells.shape[1])
        at = torch.zeros(cells.shape[:2], dtype=torch.bool, device=cells.device)
        at[torch.arange(len(cells)), pose[:, 0] * side + pose[:, 1]] = True
        return torch.where(at[..., None], floor, cells)

    def first_pickup_values(self, cells: torch.Tensor) -> torch.Tensor:
        """The value of picking up the object of each cell (N, F) before any backup of the recurrence, per task
        and goal (N, T, G): its terminal reward where the map says a cell holds an object (what the recurrence's
        pickup value is at its first step)."""
        holds = torch.sigmoid(self.holds_object(cells).squeeze(-1))  # (N,)
        reward = torch.einsum("nf,gtf->ntg", cells, self.reward_maps) + self.reward_bias.T[None]
        s, g = self.step_reward, self.gamma
        stay = s + g * (s / (1 - g))
        return holds[:, None, None] * reward + (1 - holds)[:, None, None] * stay

    def cell_map(self, cells: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(passable, holds an object) probabilities per cell (B, cells) of cell features (B, cells, F)."""
        return torch.sigmoid(self.passable(cells).squeeze(-1)), torch.sigmoid(self.holds_object(cells).squeeze(-1))

    # --- the recurrence ---------------------------------------------------------------------------------------

    def value_map(
        self,
        cells: torch.Tensor,
        goals: torch.Tensor | None = None,
        tasks: torch.Tensor | None = None,
        iterations: int | None = None,
    ) -> tuple[torch.Tensor, PlanMap]:
        """The recurrence over every pose of layouts whose cell features (B, cells, F) show no agent (see
        :meth:`without_agent`): (values (B, G, T, 4, interior) after ``iterations - 1`` backups, the map the last
        backup needs). ``tasks`` (B, G, T'): only these tasks per goal (the task axis then has T' entries); every
        (task, goal) pair has a recurrence of its own, so training may sample a few."""
        m = self._map(cells, goals, tasks)
        shape, backups = m.pick_terminal.shape, (iterations or self.config.iterations) - 1
        if not torch.is_grad_enabled():
            return torch.from_numpy(iterate(self._arrays(m), backups)).T.reshape(shape), m
        # start from the value of never picking anything up, so that the recurrence need not run that long
        v = (self.step_reward / (1 - self.gamma)).expand(shape)
        for _ in range(backups):
            v = self._backup(v, m)
        return v, m

    @torch.no_grad()
    def plan(
        self,
        cells: torch.Tensor,
        goals: torch.Tensor | None = None,
        tasks: torch.Tensor | None = None,
        iterations: int | None = None,
        doors: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> torch.Tensor:
        """The values at every pose of layouts (cell features as :meth:`value_map` takes them), without
        gradients: (B, poses, task, goal, action), a pose's row given by :meth:`pose_rows`; ``doors`` as
        :meth:`~.value_iteration_arrays.ValueIterationArrays.plan` takes it."""
        m = self._map(cells, goals, tasks, doors)
        b, g, t = m.pick_terminal.shape[:3]
        opens = None if doors is None else doors[2].astype(np.float32)
        front = _room(m.size)["front_cell"].numpy()
        arrays = self._arrays(m, None if opens is None else opens[:, front][:, None, None])
        return torch.from_numpy(plan_every_pose(arrays, (iterations or self.config.iterations) - 1, b, g, t))

    def _map(
        self,
        cells: torch.Tensor,
        goals: torch.Tensor | None,
        tasks: torch.Tensor | None,
        doors: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> PlanMap:
        """The map of layouts read from their cell features (its doors as ``doors`` reads them, without gradients:
        see :meth:`plan`); see :meth:`value_map`."""
        b = len(cells)
        size = side_of(cells.shape[1])
        front = _room(size)["front_cell"]
        if goals is None:
            goals = torch.arange(self.n_goals, device=cells.device)
        if goals.dim() == 1:
            goals = goals[None].expand(b, -1)
        passable_logit, holds_logit = self.passable(cells).squeeze(-1), self.holds_object(cells).squeeze(-1)
        passable, holds = torch.sigmoid(passable_logit), torch.sigmoid(holds_logit)
        if doors is not None:
            read = door_map(passable.numpy(), holds.numpy(), doors)
            passable, holds = torch.from_numpy(read[0]), torch.from_numpy(read[1])
        maps, bias = self.reward_maps[goals], self.reward_bias[goals]  # (B, G, T, F), (B, G, T)
        if tasks is not None:
            maps = torch.gather(maps, 2, tasks[..., None].expand(-1, -1, -1, maps.shape[-1]))
            bias = torch.gather(bias, 2, tasks)
        reward = torch.einsum("bcf,bgtf->bgtc", cells, maps) + bias[..., None]
        return PlanMap(
            size=size,
            passable_f=passable[:, front][:, None, None],  # (B, 1, 1, 4, interior)
            stay_unless_object=1 - holds[:, front][:, None, None],
            pick_terminal=holds[:, front][:, None, None] * reward[..., front],
            passable_logit=passable_logit,
            holds_logit=holds_logit,
            reward=reward,
        )

    def _moves(self, v: torch.Tensor, m: PlanMap) -> tuple[torch.Tensor, ...]:
        """Action values of one backup of values (..., 4, interior): left, right, forward, pickup."""
        g, s = self.gamma, self.step_reward
        room = _room(m.size)
        ahead = v.flatten(-2)[..., room["ahead"]].view(v.shape) * room["ahead_open"]
        stay = s + g * v
        forward = stay + g * m.passable_f * (ahead - v)
        pick = m.pick_terminal + m.stay_unless_object * stay
        return s + g * v.roll(1, dims=-2), s + g * v.roll(-1, dims=-2), forward, pick

    def _arrays(self, m: PlanMap, opens_f: np.ndarray | None = None) -> PlanArrays:
        """The no-gradient recurrence's arrays of a map (:mod:`.recurrence`)."""
        return plan_arrays(
            m.passable_f.numpy(),
            m.stay_unless_object.numpy(),
            m.pick_terminal.numpy(),
            float(self.step_reward),
            self.gamma,
            m.size,
            opens_f,
        )

    def _backup(self, v: torch.Tensor, m: PlanMap) -> torch.Tensor:
        left, right, forward, pick = self._moves(v, m)
        return torch.maximum(torch.maximum(left, right), torch.maximum(forward, pick))

    def values_at(self, v: torch.Tensor, m: PlanMap, poses: torch.Tensor) -> torch.Tensor:
        """The last backup at poses (B, P, 3) of each layout -> (B, P, task, goal, action) (the same values as
        :meth:`_moves`, computed at those poses only)."""
        size = m.size
        room = _room(size)
        here = self.pose_rows(poses, size)  # (B, P)
        left, right, ahead = (room[k][here] for k in ("left", "right", "ahead"))
        flat = v.flatten(-2)  # (B, G, T, 4 * interior)

        def at(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:  # x (B, g, t, N) -> (B, g, t, P)
            return torch.gather(x, -1, idx[:, None, None, :].expand(*x.shape[:-1], -1))

        g, s = self.gamma, self.step_reward
        v_here = at(flat, here)
        stay = s + g * v_here
        move = g * at(m.passable_f.flatten(-2), here)
        # walking into a wall reaches the padding value 0
        forward = stay + move * (at(flat, ahead) * room["ahead_open"].flatten()[here][:, None, None, :] - v_here)
        pick = at(m.pick_terminal.flatten(-2), here) + at(m.stay_unless_object.flatten(-2), here) * stay
        q = torch.stack([s + g * at(flat, left), s + g * at(flat, right), forward, pick], dim=-1)  # (B, G, T, P, A)
        return q.permute(0, 3, 2, 1, 4)

    @staticmethod
    def pose_rows(pose: Any, size: int) -> Any:
        """The rows of poses (..., 3) among the flattened (heading, interior cell) poses of a room of side ``size``
        (see :meth:`robotask.core.dynamics.RoomGeometry.pose_rows`)."""
        return room_geometry(size).pose_rows(pose)

    def front_cells(self, pose: torch.Tensor, size: int) -> torch.Tensor:
        """The grid cell in front of poses (B, 3)."""
        return _room(size)["front_cell"].flatten()[self.pose_rows(pose, size)]

    def forward_cells(
        self,
        cells: torch.Tensor,
        pose: torch.Tensor,
        goals: torch.Tensor | None = None,
        tasks: torch.Tensor | None = None,
        floor: torch.Tensor | None = None,
        iterations: int | None = None,
    ) -> torch.Tensor:
        """Values from cell features (B, cells, F) and agent poses (B, 3) -> (B, task, goal, action); ``goals``
        (K,) for every sample or (B, K) per sample; ``tasks`` (B, T') only these base tasks per sample (the task
        axis then has T' entries); ``floor`` as :meth:`without_agent` takes it."""
        if tasks is not None:
            k = self.n_goals if goals is None else goals.shape[-1]
            tasks = tasks[:, None, :].expand(-1, k, -1)
        size = side_of(cells.shape[1])
        cells = self.without_agent(cells, pose, floor)
        if not torch.is_grad_enabled():
            q = self.plan(cells, goals, tasks, iterations)
            return q[torch.arange(len(q)), self.pose_rows(pose, size)]
        v, m = self.value_map(cells, goals, tasks, iterations)
        return self.values_at(v, m, pose[:, None])[:, 0]

    def forward(self, frames: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        return self.forward_cells(self.cell_features_of_frames(frames), pose)
