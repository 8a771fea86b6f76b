"""Extended value functions: the composition algebra, the networks and the loaded value functions.

- :mod:`.algebra`: AND, OR, NOT on value tensors, the greedy policy, satisfiable goals;
- :mod:`.nets`: the value networks (a :class:`~.nets.ValueNet` protocol and a registry by name);
- :mod:`.functions`: :class:`ValueFunctions` (loading, evaluation with a cache, satisfiable goals) and artifacts.

Names load on first use, so that the network's configuration can be read, and the loaded value functions run
(numpy), without importing torch.
"""

from robotask.core.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(
        [
            "TIE",
            "best_first",
            "bounds",
            "compose",
            "expression_tasks",
            "named_goals",
            "policy",
            "q_and",
            "q_not",
            "q_or",
            "satisfiable",
            "untried_best",
        ],
        "algebra",
    ),
    **dict.fromkeys(
        [
            "MANIFEST",
            "MAPS_KEPT",
            "SCHEMA_VERSION",
            "WEIGHTS",
            "ValueFunctions",
            "check_values_manifest",
            "save_artifact",
            "trained_spec",
        ],
        "functions",
    ),
    **dict.fromkeys(
        [
            "ARCHS",
            "NETWORKS",
            "NetworkConfig",
            "ValueIterationArrays",
            "ValueIterationNet",
            "ValueNet",
            "build_network",
            "default_tiles",
        ],
        "nets",
    ),
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
