"""The value-iteration network's inference in numpy, on its trained weights: the same values as
:class:`~.value_iteration.ValueIterationNet` without gradients (up to float rounding), without importing torch."""

from __future__ import annotations

from typing import Any

import numpy as np

from robotask.core.dynamics import room_geometry, side_of
from robotask.core.spec import WorldSpec
from robotask.core.values.nets.config import NetworkConfig
from robotask.core.values.nets.recurrence import plan_arrays, plan_every_pose


def sigmoid(x: np.ndarray) -> np.ndarray:
    return 1 / (1 + np.exp(-x))


def weight_shapes(config: NetworkConfig, n_tasks: int, n_goals: int) -> dict[str, tuple[int, ...]]:
    """The shape of every weight of a value-iteration network of ``config`` (its state dict)."""
    c, f, t = config.cell_channels, config.cell_features, config.tile_size
    return {
        "cell.0.weight": (c, 3, t, t),
        "cell.0.bias": (c,),
        "cell.2.weight": (f, c, 1, 1),
        "cell.2.bias": (f,),
        "passable.weight": (1, f),
        "passable.bias": (1,),
        "holds_object.weight": (1, f),
        "holds_object.bias": (1,),
        "reward_maps": (n_goals, n_tasks, f),
        "reward_bias": (n_goals, n_tasks),
        "step_reward": (),
    }


def weights_mismatch(weights: dict[str, Any], config: NetworkConfig, n_tasks: int, n_goals: int) -> str | None:
    """What in ``weights`` (numpy arrays or torch tensors) disagrees with the network ``config`` describes: a
    missing or extra weight, a shape, or a dtype other than float32 (None when nothing does)."""
    expected = weight_shapes(config, n_tasks, n_goals)
    extra = sorted(set(weights) - set(expected))
    if extra:
        return f"a weight {extra[0]} that such a network does not have"
    for name, shape in expected.items():
        if name not in weights:
            return f"no weight {name}"
        found, dtype = tuple(weights[name].shape), str(weights[name].dtype).removeprefix("torch.")
        if found != shape:
            return f"{name} is {found}, where the manifest's network needs {shape}"
        if dtype != "float32":
            return f"{name} holds {dtype}, where the network needs float32"
    return None


def door_map(
    passable: np.ndarray, holds: np.ndarray, doors: tuple[np.ndarray, np.ndarray, np.ndarray] | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The map (passable, holds an object, opened by a toggle) (B, cells) with the door reader's reading of doors
    (None: the network's map alone, no door a toggle opens): a door holds nothing to pick up."""
    if doors is None:
        return passable, holds, None
    door, enters, opens = doors
    f = passable.dtype
    return np.where(door, enters.astype(f), passable), np.where(door, f.type(0), holds), opens.astype(f)


class ValueIterationArrays:
    """Inference of a trained value-iteration network in numpy: its per-cell encoder, its map read-outs and its
    recurrence (:mod:`.recurrence`, the same code the torch network runs without gradients)."""

    def __init__(self, config: NetworkConfig, weights: dict[str, np.ndarray], n_tasks: int, n_goals: int) -> None:
        wrong = weights_mismatch(weights, config, n_tasks, n_goals)
        if wrong is not None:
            raise ValueError(wrong)
        self.config, self.n_tasks, self.n_goals, self.gamma = config, n_tasks, n_goals, config.gamma
        w = weights
        self._w0, self._b0 = w["cell.0.weight"].reshape(config.cell_channels, -1).T.copy(), w["cell.0.bias"]
        self._w1, self._b1 = w["cell.2.weight"].reshape(config.cell_features, -1).T.copy(), w["cell.2.bias"]
        self._passable, self._passable_b = w["passable.weight"][0], w["passable.bias"][0]
        self._holds, self._holds_b = w["holds_object.weight"][0], w["holds_object.bias"][0]
        self.reward_maps, self.reward_bias = w["reward_maps"], w["reward_bias"]
        self.step_reward = np.float32(w["step_reward"])

    @staticmethod
    def refusal(trained: WorldSpec, spec: WorldSpec) -> str | None:
        """None: the recurrence plans over any room and runs as far as the step budget asks."""
        return None

    def _encode(self, patches: np.ndarray) -> np.ndarray:
        """(N, 3 * t * t) uint8 pixels, channel first -> (N, F)."""
        h = np.maximum(patches.astype(np.float32) / np.float32(255.0) @ self._w0 + self._b0, 0)
        return np.maximum(h @ self._w1 + self._b1, 0)

    def cell_features_of_tiles(self, tiles: np.ndarray) -> np.ndarray:
        """The encoder on single tiles (N, t, t, 3) uint8 -> (N, F)."""
        return self._encode(tiles.transpose(0, 3, 1, 2).reshape(len(tiles), -1))

    def cell_features_of_frames(self, frames: np.ndarray) -> np.ndarray:
        """(B, H, W, 3) uint8 frames -> (B, side * side, F), cells ordered x * side + y."""
        t, b = self.config.tile_size, len(frames)
        side = frames.shape[1] // t
        patches = frames.reshape(b, side, t, side, t, 3).transpose(0, 3, 1, 5, 2, 4)  # (B, x, y, 3, t, t)
        return self._encode(patches.reshape(b * side * side, -1)).reshape(b, side * side, -1)

    def cell_map(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(passable, holds an object) probabilities per cell (B, cells) of cell features (B, cells, F)."""
        return sigmoid(cells @ self._passable + self._passable_b), sigmoid(cells @ self._holds + self._holds_b)

    def first_pickup_values(self, cells: np.ndarray) -> np.ndarray:
        """The value of picking up the object of each cell (N, F) before any backup, per task and goal (N, T, G)."""
        holds = sigmoid(cells @ self._holds + self._holds_b)
        reward = np.einsum("nf,gtf->ntg", cells, self.reward_maps) + self.reward_bias.T[None]
        s, g = self.step_reward, self.gamma  # a Python gamma, cast to float32 in each product as torch casts it
        stay = s + g * (s / (1 - g))
        return holds[:, None, None] * reward + (1 - holds)[:, None, None] * stay

    def plan(
        self,
        cells: np.ndarray,
        goals: np.ndarray | None = None,
        tasks: np.ndarray | None = None,
        iterations: int | None = None,
        doors: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """The values at every pose of layouts without the agent (cell features (B, cells, F)): (B, poses, task,
        goal, action); ``goals`` (K,) or (B, K), ``tasks`` (B, K, T'); ``doors``: (door, entered now, opened by a
        toggle) (B, cells) Boolean, the door reader's reading, which replaces the map at doors (:func:`door_map`)."""
        b = len(cells)
        size = side_of(cells.shape[1])
        front = room_geometry(size).front_cell
        if goals is None:
            goals = np.arange(self.n_goals)
        if goals.ndim == 1:
            goals = np.broadcast_to(goals[None], (b, len(goals)))
        passable, holds, opens = door_map(*self.cell_map(cells), doors)
        maps, bias = self.reward_maps[goals], self.reward_bias[goals]  # (B, G, T, F), (B, G, T)
        if tasks is not None:
            maps = np.take_along_axis(maps, tasks[..., None], axis=2)
            bias = np.take_along_axis(bias, tasks, axis=2)
        reward = maps @ cells[:, None].transpose(0, 1, 3, 2) + bias[..., None]  # (B, G, T, cells)
        arrays = plan_arrays(
            passable[:, front][:, None, None],
            1 - holds[:, front][:, None, None],
            holds[:, front][:, None, None] * reward[..., front],
            self.step_reward,
            self.gamma,
            size,
            None if opens is None else opens[:, front][:, None, None],
        )
        g, t = reward.shape[1:3]
        return plan_every_pose(arrays, (iterations or self.config.iterations) - 1, b, g, t)


__all__ = ["ValueIterationArrays", "door_map", "sigmoid", "weight_shapes", "weights_mismatch"]
