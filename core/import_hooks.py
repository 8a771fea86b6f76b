"""Run code around the first import of a top-level module, without importing it before it is wanted.

Used for two things: registering robotask's gymnasium ids right after gymnasium loads (:mod:`.registration`), and
holding Ctrl-C back while torch's C++ extension initialises (an interrupt that lands inside it aborts the process
instead of raising ``KeyboardInterrupt``; held back, it is delivered as soon as the import is done).
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import Any


class _Around(importlib.abc.MetaPathFinder):
    """Finds one top-level module (and, with ``package``, every module below it) the usual way and executes it
    inside ``around()``."""

    def __init__(self, name: str, around: Callable[[], AbstractContextManager], package: bool = False) -> None:
        self.name, self.around, self.package = name, around, package

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> ModuleSpec | None:  # noqa: D102 (importlib's signature)
        if fullname != self.name and not (self.package and fullname.startswith(self.name + ".")):
            return None
        at = sys.meta_path.index(self)
        sys.meta_path.remove(self)
        try:
            spec = importlib.util.find_spec(fullname) if "." not in fullname else _find_below(fullname, path, target)
        finally:
            if self.package:
                sys.meta_path.insert(at, self)
        if spec is not None and spec.loader is not None:
            spec.loader = _AroundLoader(spec.loader, self.around)
        return spec


def _find_below(fullname: str, path: Sequence[str] | None, target: ModuleType | None) -> ModuleSpec | None:
    for finder in sys.meta_path:
        find = getattr(finder, "find_spec", None)
        if find is not None and (spec := find(fullname, path, target)) is not None:
            return spec
    return None


class _AroundLoader(importlib.abc.Loader):
    def __init__(self, loader: importlib.abc.Loader, around: Callable[[], AbstractContextManager]) -> None:
        self._loader, self._around = loader, around

    def create_module(self, spec: ModuleSpec) -> ModuleType | None:  # noqa: D102
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:  # noqa: D102
        with self._around():
            self._loader.exec_module(module)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._loader, name)


def around_import(name: str, around: Callable[[], AbstractContextManager], package: bool = False) -> bool:
    """Execute the top-level module ``name`` (with ``package``: and every module below it, whenever each is first
    imported) inside ``around()``; False (and nothing done) when it is already imported or a hook for it is in
    place."""
    if name in sys.modules or any(isinstance(f, _Around) and f.name == name for f in sys.meta_path):
        return False
    sys.meta_path.insert(0, _Around(name, around, package))
    return True
