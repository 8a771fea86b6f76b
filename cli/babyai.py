"""`robotask babyai`: play BabyAI's own levels from their own missions, judged by their own verifier."""

from __future__ import annotations

from pathlib import Path

import typer

from robotask.cli.errors import guarded
from robotask.cli.options import (
    BACKEND_OPT,
    EPISODES_PER_JOB,
    MAX_JOBS,
    BackendName,
    ObserveName,
    path_option,
    value,
)
from robotask.core.spec import MAX_SEED

MAX_BABYAI_EPISODES = 100_000


@guarded
def babyai(
    levels: list[str] = typer.Argument(
        None,
        metavar="[LEVEL]...",
        help="Levels, e.g. GoToLocal PickupLoc (the 'BabyAI-' prefix and version may be left out).",
    ),
    all_levels: bool = typer.Option(
        False,
        "--all",
        help="Every level minigrid registers but the Debug variants (reading the whole grid: every single-room "
        "level of box / ball / key objects).",
    ),
    strict: bool = typer.Option(
        False, "--strict", help="With --all: the Debug variants instead (strict: a wrong door or object fails)."
    ),
    one_room: bool = typer.Option(
        False, "--one-room", help="With --all: the 29 single-room levels of box / ball / key objects only."
    ),
    observe: ObserveName = typer.Option(
        ObserveName("view"),
        "--observe",
        help="What the agent reads: 'view', its own 7x7 views, as a BabyAI agent is given (it keeps a map of what "
        "it has seen and looks where it can see more); 'grid', the whole grid (a privileged reading).",
    ),
    episodes: int = typer.Option(
        100,
        "--episodes",
        metavar="N",
        min=1,
        max=MAX_BABYAI_EPISODES,
        help="Episodes per level (seeds S, S+1, ...; the bot plays the same).",
    ),
    seed: int = typer.Option(0, "--seed", metavar="S", min=0, max=MAX_SEED, help="The first episode's seed."),
    json_file: Path = path_option(
        "--json", "FILE", "Write a summary per level and every episode (seed, mission, actions, outcome)."
    ),
    plots: Path = path_option("--plots", "DIR", "Write success and steps per level as PNG (needs the 'plots' extra)."),
    models: Path = path_option(
        "--models",
        "DIR",
        "Folder with values-two and translator-two, and doors-two if it has its own door reader (default: shipped).",
    ),
    jobs: int = typer.Option(
        None,
        "--jobs",
        "-j",
        metavar="N",
        min=1,
        max=MAX_JOBS,
        show_default=False,
        help="Worker processes that play the episodes (default: the machine's cores, one per "
        f"{EPISODES_PER_JOB} episodes at most); the results are the same for every N but for the times.",
    ),
    backend: BackendName = BACKEND_OPT,  # noqa: ARG001 (applied by its callback)
) -> None:
    """Play BabyAI's levels zero-shot with the shipped two-attribute models, from each level's own mission and the
    agent's own views (rooms, mazes, doors, keys, sequences); success is the level's own reward. Reports success,
    steps against the shortest path and against minigrid's BabyAIBot on the same seeds, refused missions by reason,
    and ms per decision.

    \b
    Examples:
      robotask babyai GoToLocal PickupLoc --episodes 100
      robotask babyai BossLevel OpenDoorsOrderN4 --episodes 200 --json boss.json
      robotask babyai --all --episodes 200 --jobs 2
      robotask babyai --all --strict --episodes 200
      robotask babyai --all --one-room --episodes 1000 --seed 20261217
      robotask babyai --all --observe grid --episodes 1000 --seed 7
    """
    from robotask.cli import babyai_run  # the levels, the agent and the bot: off `babyai --help`

    babyai_run.play(
        levels, all_levels, value(observe), episodes, seed, json_file, plots, models, jobs, strict, one_room
    )
