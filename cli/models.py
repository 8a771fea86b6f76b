"""Finding and loading the shipped (or given) artifacts, with clear errors."""

from __future__ import annotations

from pathlib import Path

from robotask.cli.errors import CommandError
from robotask.core.artifacts import shipped_artifact
from robotask.core.backends import Backend, set_threads

_backend = Backend.NUMPY


def use_backend(backend: Backend | str) -> Backend:
    """Run the networks of the models this command loads with ``backend`` (the ``--backend`` option's callback)."""
    global _backend
    _backend = Backend(getattr(backend, "value", backend))
    return _backend


def backend() -> Backend:
    """The backend the models of this command run on (numpy unless ``--backend torch``)."""
    return _backend


def values_path(world: str, models: Path | None = None) -> Path:
    return shipped_artifact("values", world, models)


def translator_path(world: str, models: Path | None = None) -> Path:
    return shipped_artifact("translator", world, models)


def _inference_threads() -> None:
    """The networks are small: with torch, one thread per forward pass beats two that wait for each other."""
    set_threads(1, _backend)


def load_values(world: str, models: Path | None = None, spec=None):
    """The value functions of ``world`` serving ``spec`` (a WorldSpec; default: the room they were trained in)."""
    from robotask.core.errors import ArtifactError
    from robotask.core.values import ValueFunctions

    _inference_threads()
    path = values_path(world, models)
    try:
        return ValueFunctions.load(path, world, spec, backend=_backend)
    except ArtifactError as exc:
        raise CommandError(f"{exc}. Train it with: robotask train values --world {world}") from None


def load_translator(world: str, models: Path | None = None, checkpoint: Path | None = None):
    from robotask.core.language.model import ModelError, Translator

    _inference_threads()
    try:
        if checkpoint is not None:
            return Translator.from_pretrained(checkpoint, world)
        return Translator.load(translator_path(world, models), world, backend=_backend)
    except ModelError as exc:
        raise CommandError(f"{exc}. Train it with: robotask train translator --world {world}") from None
