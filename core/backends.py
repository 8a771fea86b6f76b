"""Which library runs the trained networks at inference: numpy (the default: no torch import, the same decisions)
or torch (what trains them, kept selectable to compare)."""

from __future__ import annotations

from enum import StrEnum
from types import ModuleType

from robotask.core.errors import InvalidInput


class Backend(StrEnum):
    NUMPY = "numpy"
    TORCH = "torch"


TORCH_INSTALL = "pip install -c constraints-cpu.txt torch==2.13.0"


class MissingBackend(InvalidInput):
    """``--backend torch`` where torch is not installed."""


def torch_backend(needs: str = "the torch backend", instead: str = " (or leave out --backend torch)") -> ModuleType:
    """torch, imported; :class:`MissingBackend` (one line saying how to install it) where it is not installed."""
    try:
        import torch
    except ImportError:
        raise MissingBackend(f"{needs} needs torch, which is not installed: {TORCH_INSTALL}{instead}") from None
    return torch


def set_threads(threads: int | None = 1, backend: Backend | str = Backend.NUMPY) -> None:
    """With the torch backend, set torch's threads (one: a decision is a few small arrays, and two threads wait for
    each other); numpy's arrays are too small for its threads to start."""
    if threads and Backend(backend) is Backend.TORCH:
        torch_backend().set_num_threads(threads)
