"""`robotask scene`: sample a scene and show it."""

from __future__ import annotations

import numpy as np
import typer
from rich.console import Console

from robotask.cli.errors import UsageError, guarded
from robotask.cli.options import World, check_world
from robotask.cli.render import render_scene


@guarded
def scene(
    world: str = World,
    seed: int = typer.Option(0, "--seed", "-s", min=0, help="Seed of the scene sampler (same seed, same scene)."),
    setting: str = typer.Option(
        "random", "--setting", help="Distractors: 'random', or at least 1-4 sharing the goal's ambiguity attribute."
    ),
    ambiguity: str = typer.Option("type", "--ambiguity", help="Attribute class the distractors share: type, colour, material."),
) -> None:
    """Sample a scene of a pickup world and render it as text, with a legend in words."""
    from robotask.core.world import SceneError, sample_scene

    check_world(world)
    try:
        sc = sample_scene(world, np.random.default_rng(seed), setting, ambiguity)
    except SceneError as exc:
        raise UsageError(str(exc)) from None
    title = f"{world}-attribute world, seed {seed}, setting {setting}" + (f", sharing {ambiguity}" if setting != "random" else "")
    Console().print(render_scene([(o.desc, o.pos) for o in sc.objects], sc.agent_pos, sc.agent_dir, title=title))
    typer.echo(f"goal: the {sc.goal_object.desc.words()}")
