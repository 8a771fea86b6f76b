"""The other users of a profile folder, as the pooled prior of a new user sees them."""

from __future__ import annotations

import typer

from robotask.cli.text import visible
from robotask.profiles.preferences import AskSettings
from robotask.profiles.store import ProfileStore


def household(
    store: ProfileStore, world: str, user: str, settings: AskSettings
) -> dict[str, list[dict[str, int]]] | None:
    """The other users' counts for the pooled prior (None when it is off); a profile that cannot be read is
    skipped with a warning naming it."""
    if not settings.population_prior:
        return None

    def warn(why: str) -> None:
        typer.echo(f"Warning: {visible(why)}; it is left out of the household prior", err=True)

    return store.population(world, user, on_skip=warn)
