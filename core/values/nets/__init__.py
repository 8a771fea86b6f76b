"""The value networks, registered by name: adding one is a module here and an entry in :data:`NETWORKS`."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from robotask.core.errors import InvalidInput
from robotask.core.lazy import lazy_exports
from robotask.core.values.nets.config import NETWORK_RANGES, NetworkConfig

if TYPE_CHECKING:
    from robotask.core.attributes import Vocabulary
    from robotask.core.values.nets.protocol import ValueNet
    from robotask.core.values.nets.value_iteration import ValueIterationNet, default_tiles
    from robotask.core.values.nets.value_iteration_arrays import ValueIterationArrays

NETWORKS: dict[str, str] = {"value-iteration": "robotask.core.values.nets.value_iteration:ValueIterationNet"}
"""Every network robotask can build, train and load, by the name a manifest records (``network.arch``), and the
class that implements it (imported when a network is built, so that naming the choices imports no torch)."""
ARCHS = tuple(NETWORKS)


def network_class(arch: str) -> type:
    """The class registered as ``arch``."""
    try:
        module, name = NETWORKS[arch].split(":")
    except KeyError:
        raise InvalidInput(f"unknown network architecture {arch!r}: choose one of {', '.join(ARCHS)}") from None
    return getattr(importlib.import_module(module), name)


def build_network(config: NetworkConfig, voc: Vocabulary) -> ValueNet:
    """A new network of ``config.arch`` for the base tasks and goals of ``voc``."""
    return network_class(config.arch)(config, len(voc.tokens), len(voc.goals))


__getattr__ = lazy_exports(
    __name__,
    {
        "ValueNet": "protocol",
        "ValueIterationNet": "value_iteration",
        "default_tiles": "value_iteration",
        "ValueIterationArrays": "value_iteration_arrays",
    },
)

__all__ = [
    "ARCHS",
    "NETWORKS",
    "NETWORK_RANGES",
    "NetworkConfig",
    "ValueIterationArrays",
    "ValueIterationNet",
    "ValueNet",
    "build_network",
    "default_tiles",
    "network_class",
]
