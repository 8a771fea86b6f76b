"""What every value network offers the rest of robotask."""

from __future__ import annotations

from typing import Any, Protocol

import torch

from robotask.core.spec import WorldSpec
from robotask.core.values.nets.config import NetworkConfig


class ValueNet(Protocol):
    """A network of extended values ``Q[task, goal, action]`` over the poses of a layout.

    Layouts reach it as cell features (B, cells, F): a frame is made of tiles and the encoder reads each tile on
    its own, so a layout's features are looked up from the features of the tiles (:meth:`cell_features_of_tiles`)."""

    config: NetworkConfig
    n_tasks: int
    n_goals: int

    @staticmethod
    def refusal(trained: WorldSpec, spec: WorldSpec) -> str | None:
        """Why a network trained in ``trained`` cannot serve ``spec`` (None: it can)."""
        ...

    def cell_features_of_tiles(self, tiles: torch.Tensor) -> torch.Tensor:
        """The encoder on single tiles (N, t, t, 3) uint8 -> (N, F)."""
        ...

    def cell_features_of_frames(self, frames: torch.Tensor) -> torch.Tensor:
        """(B, H, W, 3) uint8 frames -> (B, cells, F), cells ordered x * side + y."""
        ...

    def plan(
        self,
        cells: torch.Tensor,
        goals: torch.Tensor | None = None,
        tasks: torch.Tensor | None = None,
        iterations: int | None = None,
        doors: Any = None,
    ) -> torch.Tensor:
        """Values at every pose of layouts without the agent: (B, poses, task, goal, action), rows in the order of
        :meth:`robotask.core.dynamics.RoomGeometry.pose_rows`. ``goals`` (B, K) and ``tasks`` (B, K, T') select
        the goals and the tasks of each goal; ``iterations``: how far it plans (default: the config's)."""
        ...

    def cell_map(self, cells: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """What the network reads of each cell (B, cells): the probability that it can be entered, and that it
        holds an object (what satisfiable goals need to know of reachability)."""
        ...

    def forward_cells(
        self,
        cells: torch.Tensor,
        pose: torch.Tensor,
        goals: torch.Tensor | None = None,
        tasks: torch.Tensor | None = None,
        floor: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Values at agent poses (B, 3) of cell features that show the agent -> (B, task, goal, action)."""
        ...
