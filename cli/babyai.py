"""`robotask babyai`: play BabyAI's own single-room levels from their own missions, judged by their own verifier."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich import box
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from robotask.cli.errors import UsageError, guarded
from robotask.cli.options import (
    BACKEND_OPT,
    BackendName,
    ObserveName,
    check_output_dir,
    check_output_file,
    path_option,
    value,
)
from robotask.cli.options import backend as current_backend
from robotask.cli.text import shown
from robotask.core.artifacts import atomic_write_text
from robotask.core.spec import MAX_SEED

MAX_BABYAI_EPISODES = 100_000


@guarded
def babyai(
    levels: list[str] = typer.Argument(
        None,
        metavar="[LEVEL]...",
        help="Levels, e.g. GoToLocal PickupLoc (the 'BabyAI-' prefix and version may be left out).",
    ),
    all_levels: bool = typer.Option(False, "--all", help="Every single-room level of box / ball / key objects."),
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
    models: Path = path_option("--models", "DIR", "Folder with values-two and translator-two (default: shipped)."),
    backend: BackendName = BACKEND_OPT,  # noqa: ARG001 (applied by its callback)
) -> None:
    """Play BabyAI's single-room levels zero-shot with the shipped two-attribute models, from each level's own
    mission; success is the level's own reward. Reports success, steps against the shortest path and against
    minigrid's BabyAIBot on the same seeds, refused missions by reason, and ms per decision.

    \b
    Examples:
      robotask babyai GoToLocal PickupLoc --episodes 100
      robotask babyai --all --episodes 1000 --seed 7 --json babyai.json
    """
    from robotask.core.loop.babyai import LEVELS, check_level

    if all_levels and levels:
        raise UsageError("give levels or --all, not both")
    names = list(LEVELS) if all_levels else list(levels or [])
    if not names:
        raise UsageError("name at least one level (e.g. GoToLocal), or give --all")
    names = [check_level(name) for name in names]  # an unknown or multi-room level: refused before any work
    if json_file is not None:
        check_output_file(json_file, "--json")
    if plots is not None:
        check_output_dir(plots, "--plots")

    from robotask.core.loop.agent import Agent
    from robotask.core.loop.babyai import as_json, run, summary

    screen = Console()
    agent = Agent.for_world("two", models, backend=current_backend())
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task("episodes", total=episodes * len(names))
        results = run(
            agent,
            names,
            episodes,
            seed,
            lambda level, ep: bar.update(task, advance=1, description=level),
            value(observe),
        )
    screen.print(_table([summary(eps) for eps in results.values()], seed, episodes, value(observe)))
    screen.print(COLUMNS_EXPLAINED)
    if json_file is not None:
        json_file.parent.mkdir(parents=True, exist_ok=True)  # checked before the episodes: it can be made
        atomic_write_text(json_file, json.dumps(as_json(results), indent=1) + "\n")
        screen.print(f"wrote {shown(json_file)}")
    if plots is not None:
        from robotask.cli.report import babyai_plot

        screen.print(f"wrote {shown(babyai_plot(results, plots))}")


COLUMNS_EXPLAINED = (
    "success: episodes the level's own reward judged done; bot: minigrid's BabyAIBot on the same seeds; steps, bot "
    "steps: mean steps on the episodes both solved; vs best: steps over the shortest path (pick up and go to, where "
    "the planner knows it); refused: missions not carried out, by reason; ms: mean time of a decision."
)


def _table(rows: list[dict], seed: int, episodes: int, observe: str) -> Table:

    reads = "from its own views" if observe == "view" else "reading the whole grid"
    table = Table(
        title=f"BabyAI, {episodes} episode{'s' if episodes != 1 else ''} a level from seed {seed}, the agent {reads}: "
        "success by the level's own reward, steps where both succeeded",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    for col in ("level", "success", "bot", "steps", "bot steps", "vs best", "refused", "ms"):
        table.add_column(
            col,
            justify="left" if col in ("level", "refused") else "right",
            no_wrap=col != "refused",
            min_width=len(col),
        )
    for r in rows:
        refused = ", ".join(f"{k} {v}" for k, v in r["refused"].items()) or "-"
        if r["failed_after_acting"]:
            refused += f"; failed {r['failed_after_acting']}"
        table.add_row(
            r["level"].removeprefix("BabyAI-").rsplit("-v", 1)[0],
            f"{r['success']:.1%}",
            f"{r['bot_success']:.1%}",
            _num(r["mean_steps_same_episodes"]),
            _num(r["bot_mean_steps_same_episodes"]),
            "-" if r["steps_over_shortest"] is None else f"{r['steps_over_shortest']:+.1%}",
            refused,
            _num(r["ms_per_decision"]),
        )
    return table


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"
