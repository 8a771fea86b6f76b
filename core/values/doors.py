"""The door reader: the part of the learned map that reads door cells, in numpy (no torch import).

A small per-cell encoder of its own (kernel = stride = tile, as the value network's) with three read-outs, each
learned from minigrid transitions by ``robotask train doors`` (:mod:`robotask.core.training.doors`):

- ``gate``: the cell is one a toggle opens or closes (for something held) and a pickup does not take: a door;
- ``passable``: a step forward enters it now (an open door);
- ``opens``: a toggle lets the next step forward enter it, given what the agent holds (a closed door; a locked one
  only while the key of its colour is held), read from the cell and the held object's tile together.

Where the gate reads a cell as a door (more likely than not), its passable and opens readings replace the value
network's map there (a door holds nothing to pick up); every other cell keeps the value network's map unchanged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robotask.core.artifacts import check_header, read_manifest, read_weights, shipped_artifact
from robotask.core.errors import ArtifactError, DoorReaderError
from robotask.core.values.nets.value_iteration_arrays import sigmoid

DOORS_KIND = "door-reader"
DOORS_SCHEMA = 1
DOOR_WEIGHTS = "doors.safetensors"


@dataclass(frozen=True)
class DoorConfig:
    """The door reader's architecture."""

    tile_size: int = 8
    """Pixels per cell (the value network's)."""
    channels: int = 16
    """Channels of the per-cell convolution."""
    features: int = 16
    """Features per cell."""
    hidden: int = 32
    """Hidden units of the opens read-out (over the cell's and the held object's features)."""


def door_weight_shapes(c: DoorConfig) -> dict[str, tuple[int, ...]]:
    """The shape of every weight of a door reader of ``c`` (its state dict)."""
    t, k, f, h = c.tile_size, c.channels, c.features, c.hidden
    return {
        "cell.0.weight": (k, 3, t, t),
        "cell.0.bias": (k,),
        "cell.2.weight": (f, k),
        "cell.2.bias": (f,),
        "gate.weight": (1, f),
        "gate.bias": (1,),
        "passable.weight": (1, f),
        "passable.bias": (1,),
        "opens.0.weight": (h, 2 * f),
        "opens.0.bias": (h,),
        "opens.2.weight": (1, h),
        "opens.2.bias": (1,),
    }


class DoorReader:
    """A trained door reader's inference in numpy."""

    def __init__(self, config: DoorConfig, weights: dict[str, np.ndarray]) -> None:
        shapes = door_weight_shapes(config)
        if set(weights) != set(shapes) or any(tuple(weights[k].shape) != s for k, s in shapes.items()):
            raise ValueError("the door reader's weights do not match its config")
        self.config = config
        w = {k: np.asarray(v, dtype=np.float32) for k, v in weights.items()}
        self._w0, self._b0 = w["cell.0.weight"].reshape(config.channels, -1).T.copy(), w["cell.0.bias"]
        self._w1, self._b1 = w["cell.2.weight"].T.copy(), w["cell.2.bias"]
        self._gate, self._gate_b = w["gate.weight"][0], w["gate.bias"][0]
        self._pass, self._pass_b = w["passable.weight"][0], w["passable.bias"][0]
        self._o0, self._o0_b = w["opens.0.weight"].T.copy(), w["opens.0.bias"]
        self._o1, self._o1_b = w["opens.2.weight"][0], w["opens.2.bias"][0]

    def features(self, tiles: np.ndarray) -> np.ndarray:
        """(N, t, t, 3) uint8 tiles -> (N, features)."""
        x = tiles.transpose(0, 3, 1, 2).reshape(len(tiles), -1).astype(np.float32) / np.float32(255.0)
        return np.maximum(np.maximum(x @ self._w0 + self._b0, 0) @ self._w1 + self._b1, 0)

    def read(self, tiles: np.ndarray, held: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per tile (N, t, t, 3), with the tile of what is held (t, t, 3; the floor tile when nothing is): the
        probabilities (N,) that it is a door, that a step forward enters it, and that a toggle opens it."""
        cells, hand = self.features(tiles), self.features(held[None])
        with np.errstate(over="ignore"):  # a logit far below zero: the probability 0 it rounds to
            return self._read(cells, hand)

    def _read(self, cells: np.ndarray, hand: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        both = np.concatenate([cells, np.broadcast_to(hand, cells.shape)], axis=1)
        opens = np.maximum(both @ self._o0 + self._o0_b, 0) @ self._o1 + self._o1_b
        return sigmoid(cells @ self._gate + self._gate_b), sigmoid(cells @ self._pass + self._pass_b), sigmoid(opens)


@dataclass(frozen=True)
class DoorTable:
    """What the door reader reads of every tile of a world's table, for one thing held: Boolean (codes,) arrays."""

    door: np.ndarray
    passable: np.ndarray
    """Where ``door``: a step forward enters it."""
    opens: np.ndarray
    """Where ``door`` and not ``passable``: a toggle opens it."""


def door_table(reader: DoorReader, tiles: np.ndarray, held_tile: np.ndarray) -> DoorTable:
    """The door reader's reading of every tile (codes, t, t, 3) with ``held_tile`` held, as decisions (more likely
    than not)."""
    gate, passable, opens = reader.read(tiles, held_tile)
    door = gate > 0.5
    enter = door & (passable > 0.5)
    return DoorTable(door=door, passable=enter, opens=door & ~enter & (opens > 0.5))


def load_door_reader(world: str, path: str | Path | None = None) -> DoorReader | None:
    """The door reader of ``world`` (the shipped one unless ``path``); None where none was trained (a shipped one
    missing); an artifact that is there but wrong is refused (:class:`DoorReaderError`)."""
    folder = Path(path) if path is not None else shipped_artifact("doors", world)
    if path is None and not (folder / "manifest.json").is_file():
        return None
    try:
        manifest = read_manifest(folder, [DOOR_WEIGHTS], DOORS_KIND)
        check_header(manifest, folder / "manifest.json", DOORS_KIND, DOORS_SCHEMA, world)
        config = DoorConfig(**manifest["network"])
        return DoorReader(config, read_weights(folder / DOOR_WEIGHTS))
    except (ArtifactError, KeyError, TypeError, ValueError, OSError) as exc:
        raise DoorReaderError(f"door reader {folder}: {exc}") from None


def config_dict(config: DoorConfig) -> dict[str, Any]:
    return asdict(config)


__all__ = [
    "DOORS_KIND",
    "DOORS_SCHEMA",
    "DOOR_WEIGHTS",
    "DoorConfig",
    "DoorReader",
    "DoorTable",
    "door_table",
    "door_weight_shapes",
    "load_door_reader",
]
