"""A torch value network behind the arrays-in, arrays-out interface that :class:`ValueFunctions` uses (the
``--backend torch`` path, and any network training hands over)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import save_file

from robotask.core.spec import WorldSpec
from robotask.core.values.nets import build_network
from robotask.core.values.nets.protocol import ValueNet


def _tensor(x: np.ndarray | None, dtype: torch.dtype | None = None) -> torch.Tensor | None:
    return None if x is None else torch.as_tensor(np.array(x), dtype=dtype)  # a copy: views may be read-only


class TorchInference:
    """The inference of a torch :class:`ValueNet`, numpy arrays in and out, without gradients."""

    def __init__(self, net: ValueNet) -> None:
        self.module: Any = net.eval()  # type: ignore[attr-defined]
        self.config, self.n_tasks, self.n_goals = net.config, net.n_tasks, net.n_goals
        if hasattr(net, "first_pickup_values"):
            self.first_pickup_values = self._first_pickup_values

    def refusal(self, trained: WorldSpec, spec: WorldSpec) -> str | None:
        return type(self.module).refusal(trained, spec)

    @torch.inference_mode()
    def cell_features_of_tiles(self, tiles: np.ndarray) -> np.ndarray:
        return self.module.cell_features_of_tiles(torch.as_tensor(tiles)).numpy()

    @torch.inference_mode()
    def cell_features_of_frames(self, frames: np.ndarray) -> np.ndarray:
        return self.module.cell_features_of_frames(torch.as_tensor(frames)).numpy()

    @torch.inference_mode()
    def cell_map(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        passable, holds = self.module.cell_map(torch.as_tensor(cells))
        return passable.numpy(), holds.numpy()

    @torch.inference_mode()
    def _first_pickup_values(self, cells: np.ndarray) -> np.ndarray:
        return self.module.first_pickup_values(torch.as_tensor(cells)).numpy()

    @torch.inference_mode()
    def plan(
        self,
        cells: np.ndarray,
        goals: np.ndarray | None = None,
        tasks: np.ndarray | None = None,
        iterations: int | None = None,
        doors: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        q = self.module.plan(
            torch.as_tensor(cells), _tensor(goals, torch.long), _tensor(tasks, torch.long), iterations, doors=doors
        )
        return q.numpy()


def network(config: Any, voc: Any, weights: dict[str, torch.Tensor]) -> ValueNet:
    """The torch network of ``config`` for ``voc``, with ``weights`` loaded."""
    net = build_network(config, voc)
    net.load_state_dict(weights)  # type: ignore[attr-defined]
    return net


def save_weights(net: ValueNet, path: Path) -> None:
    """Write a torch network's weights as a safetensors file."""
    state = {k: v.contiguous() for k, v in net.state_dict().items()}  # type: ignore[attr-defined]
    save_file(state, str(path))
