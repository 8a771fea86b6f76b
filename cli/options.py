"""Option types and checks shared by the commands."""

from __future__ import annotations

import typer

from robotask.cli.errors import UsageError

WORLD_HELP = "World: 'two' (type x colour) or 'three' (type x colour x material)."
World = typer.Option("two", "--world", "-w", help=WORLD_HELP)


def check_world(world: str) -> str:
    if world not in ("two", "three"):
        raise UsageError(f"unknown world {world!r}: choose 'two' or 'three'")
    return world
