"""Extended value functions: the composition algebra, the networks and the loaded value functions.

- :mod:`.algebra`: AND, OR, NOT on value tensors, the greedy policy, satisfiable goals;
- :mod:`.nets`: the value networks (a :class:`~.nets.ValueNet` protocol and a registry by name);
- :mod:`.functions`: :class:`ValueFunctions` (loading, evaluation with a cache, satisfiable goals) and artifacts.
"""

from robotask.core.dynamics import N_ACTIONS
from robotask.core.values.algebra import (
    bounds, compose, expression_tasks, policy, q_and, q_not, q_or, satisfiable, untried_best,
)
from robotask.core.values.functions import (
    MANIFEST, MAPS_KEPT, SCHEMA_VERSION, WEIGHTS, ValueFunctions, check_values_manifest, default_tiles,
    save_artifact, trained_spec,
)
from robotask.core.values.nets import ARCHS, NETWORKS, NetworkConfig, ValueIterationNet, ValueNet, build_network

__all__ = [
    "ARCHS", "MANIFEST", "MAPS_KEPT", "NETWORKS", "N_ACTIONS", "NetworkConfig", "SCHEMA_VERSION", "ValueFunctions",
    "ValueIterationNet", "ValueNet", "WEIGHTS", "bounds", "build_network", "check_values_manifest", "compose",
    "default_tiles", "expression_tasks", "policy", "q_and", "q_not", "q_or", "satisfiable", "save_artifact",
    "trained_spec", "untried_best",
]
