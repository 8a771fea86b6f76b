"""robotask's gymnasium ids, registered as soon as both robotask and gymnasium are imported.

``import robotask`` calls :func:`register_when_gymnasium_loads`: where gymnasium is already imported the ids are
registered at once, else right after gymnasium's own import finishes. So ``gymnasium.make("robotask/Pickup2-v0")``
works after ``import robotask`` in either order, while a command that never touches gymnasium (``robotask
--help``) does not pay for importing it. Registration names the entry point as a string: it imports neither
minigrid nor torch.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

from robotask.core.import_hooks import around_import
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


def register_when_gymnasium_loads() -> None:
    """Register the ids now if gymnasium is imported, else as soon as it is."""
    if "gymnasium" in sys.modules:
        register_envs()
    else:
        around_import("gymnasium", _then_register)


@contextmanager
def _then_register() -> Iterator[None]:
    yield
    register_envs()
