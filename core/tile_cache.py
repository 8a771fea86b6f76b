"""The tiles minigrid draws, kept on disk between runs: drawing them (minigrid fills each pixel of each tile in
Python) is most of what a cold ``say`` spends beyond its imports.

A table is read back only when it was drawn by the same minigrid and the same drawing code of robotask's (the key
holds minigrid's version and a digest of ``world.py``, where robotask draws its objects), and when it has the shape
a fresh table has; anything else is drawn again. The folder is ``$ROBOTASK_CACHE`` if set (empty: no cache), else
the user's cache directory; a folder that cannot be written is left alone.
"""

from __future__ import annotations

import hashlib
import io
import os
from collections.abc import Callable
from pathlib import Path

import minigrid
import numpy as np
from platformdirs import user_cache_dir

from robotask.core.artifacts import atomic_write_bytes

ENV_VAR = "ROBOTASK_CACHE"


def cache_dir() -> Path | None:
    """Where tables are kept (None: nowhere)."""
    if ENV_VAR in os.environ:
        return Path(os.environ[ENV_VAR]) if os.environ[ENV_VAR] else None
    return Path(user_cache_dir("robotask"))


def _key(world: str, tile_size: int) -> str:
    drawing = (Path(__file__).resolve().parent / "world.py").read_bytes()
    digest = hashlib.sha256(minigrid.__version__.encode() + b"\0" + drawing).hexdigest()[:16]
    return f"tiles-{world}-{tile_size}-{digest}.npy"


def cached_tiles(world: str, tile_size: int, count: int, draw: Callable[[], np.ndarray]) -> np.ndarray:
    """The table of ``count`` tiles of ``world`` at ``tile_size`` pixels: read back, or drawn by ``draw()`` (and
    kept)."""
    folder = cache_dir()
    if folder is None:
        return draw()
    path = folder / _key(world, tile_size)
    try:
        table = np.load(path, allow_pickle=False)
        if table.dtype == np.uint8 and table.shape == (count, tile_size, tile_size, 3):
            return table
    except (OSError, ValueError):  # not there yet, or not a table
        pass
    table = draw()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, _npy(table))
    except OSError:  # a folder that cannot be written: drawn again next time
        pass
    return table


def _npy(table: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.save(out, table, allow_pickle=False)
    return out.getvalue()


__all__ = ["ENV_VAR", "cache_dir", "cached_tiles"]
