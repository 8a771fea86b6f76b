"""The replay buffer of value-function training."""

from __future__ import annotations

import numpy as np

from robotask.core.dynamics import FORWARD, PICKUP


class Replay:
    """Transitions as compact layouts; pickup transitions are indexed separately for oversampling."""

    def __init__(self, capacity: int, cells: int) -> None:
        """``cells``: the cells of a layout (its side squared, walls included)."""
        self.capacity = capacity
        self.codes = np.zeros((capacity, cells), dtype=np.uint8)
        self.pose = np.zeros((capacity, 3), dtype=np.int64)
        self.next_pose = np.zeros((capacity, 3), dtype=np.int64)
        self.action = np.zeros(capacity, dtype=np.int64)
        self.picked = np.zeros(capacity, dtype=np.int64)
        self.size = self.head = 0
        self.revisit = np.zeros(capacity, dtype=bool)
        self.pickups: list[int] = []
        self.noops: list[int] = []
        self.revisits: list[int] = []

    def add(
        self,
        codes: np.ndarray,
        pose: np.ndarray,
        action: int,
        next_pose: np.ndarray,
        picked: int,
        revisit: bool = False,
    ) -> None:
        """One transition: ``action`` from (codes, pose), ending with the pickup of goal ``picked`` (terminal) or,
        when ``picked`` is -1, at ``next_pose`` (bootstrap). ``revisit``: its episode had been at this pose before."""
        h = self.head
        self.codes[h], self.pose[h], self.next_pose[h] = codes.reshape(-1), pose, next_pose
        self.action[h], self.picked[h], self.revisit[h] = action, picked, revisit
        if revisit:
            self.revisits.append(h)
        if picked >= 0:
            self.pickups.append(h)
        elif self._is_noop(h):
            self.noops.append(h)
        self.head = (h + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        if len(self.pickups) > self.capacity // 4:
            # drop pickup indices that the ring has overwritten since
            self.pickups = [i for i in self.pickups if self.picked[i] >= 0][-self.capacity // 8 :]
        if len(self.noops) > self.capacity // 4:
            self.noops = [i for i in self.noops if self._is_noop(i)][-self.capacity // 8 :]
        if len(self.revisits) > self.capacity // 4:
            self.revisits = [i for i in self.revisits if self.revisit[i]][-self.capacity // 8 :]

    def _is_noop(self, i: int) -> bool:
        """Transition ``i`` left the agent where it was (a pickup facing nothing, a step into a wall or object)."""
        return bool(
            self.picked[i] < 0 and (self.pose[i] == self.next_pose[i]).all() and self.action[i] in (PICKUP, FORWARD)
        )

    def sample(
        self,
        n: int,
        pickup_fraction: float,
        rng: np.random.Generator,
        noop_fraction: float = 0.0,
        revisit_fraction: float = 0.0,
    ) -> np.ndarray:
        """``n`` indices: shares drawn from the pickup, the no-op and the revisit transitions, the rest uniformly."""
        parts: list[np.ndarray] = []
        pools = ((self.pickups, pickup_fraction), (self.noops, noop_fraction), (self.revisits, revisit_fraction))
        for pool, fraction in pools:
            k = min(int(n * fraction), len(pool), n - sum(len(p) for p in parts))
            if k:
                parts.append(np.asarray(pool)[rng.integers(len(pool), size=k)])
        taken = sum(len(p) for p in parts)
        parts.append(rng.integers(self.size, size=n - taken))
        return np.concatenate(parts)
