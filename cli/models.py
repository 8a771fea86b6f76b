"""Finding and loading the shipped (or given) artifacts, with clear errors."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from robotask.cli.errors import CommandError
from robotask.cli.options import backend
from robotask.core.artifacts import shipped_artifact
from robotask.core.backends import set_threads
from robotask.core.errors import ArtifactError, DoorReaderError

if TYPE_CHECKING:
    from robotask.core.language.model import Translator
    from robotask.core.spec import WorldSpec
    from robotask.core.values import ValueFunctions


def values_path(world: str, models: Path | None = None) -> Path:
    return shipped_artifact("values", world, models)


def translator_path(world: str, models: Path | None = None) -> Path:
    return shipped_artifact("translator", world, models)


def _inference_threads() -> None:
    """The networks are small: with torch, one thread per forward pass beats two that wait for each other."""
    set_threads(1, backend())


def load_values(world: str, models: Path | None = None, spec: WorldSpec | None = None) -> ValueFunctions:
    """The value functions of ``world`` serving ``spec`` (a WorldSpec; default: the room they were trained in)."""
    from robotask.core.values import ValueFunctions

    _inference_threads()
    path = values_path(world, models)
    try:
        return ValueFunctions.load(path, world, spec, backend=backend())
    except ArtifactError as exc:
        kind = "doors" if isinstance(exc, DoorReaderError) else "values"
        raise CommandError(f"{exc}. Train it with: robotask train {kind} --world {world}") from None


def load_translator(world: str, models: Path | None = None, checkpoint: Path | None = None) -> Translator:
    from robotask.core.language.model import ModelError, Translator

    _inference_threads()
    try:
        if checkpoint is not None:
            return Translator.from_pretrained(checkpoint, world)
        return Translator.load(translator_path(world, models), world, backend=backend())
    except ModelError as exc:
        raise CommandError(f"{exc}. Train it with: robotask train translator --world {world}") from None
