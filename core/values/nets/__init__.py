"""The value networks, registered by name: adding one is a module here and an entry in :data:`NETWORKS`."""

from __future__ import annotations

from robotask.core.attributes import Vocabulary
from robotask.core.values.nets.config import NETWORK_RANGES, NetworkConfig
from robotask.core.values.nets.protocol import ValueNet
from robotask.core.values.nets.value_iteration import ValueIterationNet

NETWORKS: dict[str, type] = {"value-iteration": ValueIterationNet}
"""Every network robotask can build, train and load, by the name a manifest records (``network.arch``)."""
ARCHS = tuple(NETWORKS)


def network_class(arch: str) -> type:
    try:
        return NETWORKS[arch]
    except KeyError:
        raise ValueError(f"unknown network architecture {arch!r}: choose one of {', '.join(ARCHS)}") from None


def build_network(config: NetworkConfig, voc: Vocabulary) -> ValueNet:
    """A new network of ``config.arch`` for the base tasks and goals of ``voc``."""
    return network_class(config.arch)(config, len(voc.tokens), len(voc.goals))


__all__ = ["ARCHS", "NETWORKS", "NETWORK_RANGES", "NetworkConfig", "ValueIterationNet", "ValueNet", "build_network",
           "network_class"]
