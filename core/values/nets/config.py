"""The architecture settings every value network is built from (recorded in each artifact's manifest)."""

from __future__ import annotations

from dataclasses import dataclass

from robotask.core.ranges import Range


@dataclass
class NetworkConfig:
    """Architecture of the value network."""

    arch: str = "value-iteration"
    """The network architecture, by the name it is registered under."""
    tile_size: int = 8
    """Pixels per grid cell of the RGB frame the network sees (12 gives the thesis' 84x84x3)."""
    cell_channels: int = 32
    """Channels of the per-cell convolution (kernel = stride = tile size)."""
    cell_features: int = 32
    """Features per cell after the 1x1 layer."""
    iterations: int = 16
    """Steps of the recurrence in training (the longest path it plans, in actions); acting runs at least as many
    as the world's step budget."""
    gamma: float = 0.97
    """The discount of the recurrence (training requires the rewards' discount)."""


NETWORK_RANGES = {
    "tile_size": Range(1, 64),
    "cell_channels": Range(1),
    "cell_features": Range(1),
    "iterations": Range(2, 1024),
    "gamma": Range(0, 1, open_lo=True),
}
"""What a network setting may be: in a run, as a ``train values`` option, in a manifest's ``network`` (its types
come from :class:`NetworkConfig`; ``arch`` is checked against the registry)."""
