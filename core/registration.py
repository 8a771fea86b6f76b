"""robotask's gymnasium ids, registered as soon as both robotask and gymnasium are imported.

``import robotask`` calls :func:`register_when_gymnasium_loads`: where gymnasium is already imported the ids are
registered at once, else right after gymnasium's own import finishes. So ``gymnasium.make("robotask/Pickup2-v0")``
works after ``import robotask`` in either order, while a command that never touches gymnasium (``robotask
--help``) does not pay for importing it. Registration names the entry point as a string: it imports neither
minigrid nor torch.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from collections.abc import Callable
from types import ModuleType

from robotask.core.spec import WorldSpec

ROOM_IDS = (8, 12, 16)
"""Rooms beside the thesis' 5x5 that have gymnasium ids of their own (any other size: pass a WorldSpec)."""


def env_ids() -> dict[str, WorldSpec]:
    """The gymnasium ids and their worlds: ``robotask/Pickup2-v0`` and ``robotask/Pickup3-v0`` (the thesis' 5x5
    room), and ``robotask/Pickup2-8x8-v0`` ... ``robotask/Pickup3-16x16-v0`` (default distractors and budget)."""
    ids = {}
    for world, digit in (("two", 2), ("three", 3)):
        ids[f"robotask/Pickup{digit}-v0"] = WorldSpec(world)
        for room in ROOM_IDS:
            ids[f"robotask/Pickup{digit}-{room}x{room}-v0"] = WorldSpec(world, room)
    return ids


def register_envs() -> None:
    """Register :func:`env_ids` with gymnasium (once)."""
    import gymnasium as gym

    for name, spec in env_ids().items():
        if name not in gym.registry:
            gym.register(id=name, entry_point="robotask.core.world:PickupEnv", kwargs={"world_spec": spec})


class _AfterImport(importlib.abc.MetaPathFinder):
    """Finds one top-level module the usual way and runs ``then`` once that module has been executed."""

    def __init__(self, name: str, then: Callable[[], None]) -> None:
        self.name, self.then = name, then

    def find_spec(self, fullname, path, target=None):  # noqa: D102 (importlib's signature)
        if fullname != self.name:
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is not None and spec.loader is not None:
            spec.loader = _ThenLoader(spec.loader, self.then)
        return spec


class _ThenLoader(importlib.abc.Loader):
    def __init__(self, loader: importlib.abc.Loader, then: Callable[[], None]) -> None:
        self._loader, self._then = loader, then

    def create_module(self, spec):  # noqa: D102
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:  # noqa: D102
        self._loader.exec_module(module)
        self._then()

    def __getattr__(self, name: str):
        return getattr(self._loader, name)


def register_when_gymnasium_loads() -> None:
    """Register the ids now if gymnasium is imported, else as soon as it is."""
    if "gymnasium" in sys.modules:
        register_envs()
    elif not any(isinstance(f, _AfterImport) and f.name == "gymnasium" for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterImport("gymnasium", register_envs))
