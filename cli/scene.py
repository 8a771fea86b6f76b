"""`robotask scene`: sample a scene and show it."""

from __future__ import annotations

import numpy as np
import typer

from robotask.cli.errors import guarded
from robotask.cli.options import (
    PLAIN_OPT,
    ClassName,
    Distractors,
    Room,
    SettingName,
    World,
    WorldName,
    refuse_with,
    value,
    world_spec,
)
from robotask.cli.render import make_console, render_scene
from robotask.core.spec import MAX_SEED


@guarded
def scene(
    ctx: typer.Context,
    world: WorldName = World,
    room: int = Room,
    distractors: int = Distractors,
    seed: int = typer.Option(
        0, "--seed", "-s", metavar="N", min=0, max=MAX_SEED, help="Seed of the scene sampler (same seed, same scene)."
    ),
    setting: SettingName = typer.Option(
        SettingName("random"),
        "--setting",
        help="Distractors: random, or at least 1-4 of them sharing the goal's value of the ambiguity class.",
    ),
    ambiguity: ClassName = typer.Option(
        ClassName("type"), "--ambiguity", help="The class whose value the distractors share (setting 1-4)."
    ),
    plain: bool = PLAIN_OPT,
) -> None:
    """Sample a scene of a pickup world and render it as text, with a legend in words.

    Each object shows its type by a glyph, its colour by a letter as well as its hue, and its material by a
    letter (m metal, p plastic); rows and columns are numbered. --plain gives the same information in ASCII
    without colour.

    \b
    Examples:
      robotask scene --seed 7
      robotask scene --world three --setting 2 --ambiguity colour
      robotask scene --seed 7 --plain
      robotask scene --room 12 --seed 3
    """
    from robotask.core.world import sample_scene

    spec = world_spec(world, room, distractors)
    setting, ambiguity = value(setting), value(ambiguity)
    if setting == "random":
        refuse_with(ctx, ("ambiguity",), "by --setting random (give --setting 1-4)")
    sc = sample_scene(spec, np.random.default_rng(seed), setting, ambiguity)  # SceneError: bad input (exit 2)
    title = f"{spec.world}-attribute world, seed {seed}, setting {setting}" + (
        f", sharing {ambiguity}" if setting != "random" else ""
    )
    if not spec.is_thesis_room:
        title += f", {spec.label()}"
    make_console(plain).print(
        render_scene(
            [(o.desc, o.pos) for o in sc.objects], sc.agent_pos, sc.agent_dir, title=title, plain=plain, size=spec.grid
        )
    )
    typer.echo(f"goal: the {sc.goal_object.desc.words()}")
