"""Many pickup worlds stepped together in numpy, for training and its evaluations."""

from __future__ import annotations

from typing import Any

import numpy as np

from robotask.core.dynamics import step_layouts
from robotask.core.spec import WorldSpec
from robotask.core.world import sample_scene, with_agent


class VecWorld:
    """``n`` pickup worlds of ``spec`` stepped together; an episode ends at any pickup or after the step budget."""

    def __init__(self, spec: WorldSpec, n: int, rng: np.random.Generator, scenes: list | None = None) -> None:
        """``scenes``: the first episodes (default: sampled from ``rng``)."""
        self.spec, self.n, self.rng = spec, n, rng
        self.codes = np.zeros((n, spec.grid, spec.grid), dtype=np.uint8)
        self.pos = np.zeros((n, 2), dtype=np.int64)
        self.dir = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)
        for i in range(n):
            self.reset(i, scenes[i] if scenes is not None else None)

    def reset(self, i: int, scene: Any = None) -> Any:
        """Start a new episode in world ``i``; returns its scene."""
        scene = scene or sample_scene(self.spec, self.rng)
        self.codes[i] = scene.codes()
        self.pos[i] = scene.agent_pos
        self.dir[i] = scene.agent_dir
        self.t[i] = 0
        return scene

    def pose(self) -> np.ndarray:
        return np.concatenate([self.pos, self.dir[:, None]], axis=1)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply actions (0 left, 1 right, 2 forward, 3 pickup). Returns (picked goal index or -1, timed out)."""
        next_pose, picked = step_layouts(self.codes, self.pose(), actions)
        self.pos, self.dir = next_pose[:, :2], next_pose[:, 2]
        self.t += 1
        timeout = (self.t >= self.spec.budget) & (picked < 0)
        return picked, timeout


def agent_codes(world: str, codes: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Layouts (B, side, side) with the agent's tile code written at its cell, flattened to (B, side * side) as
    x * side + y."""
    side = codes.shape[-1]
    return with_agent(world, codes.reshape(len(codes), side, side), pose[:, :2], pose[:, 2]).reshape(len(codes), -1)
