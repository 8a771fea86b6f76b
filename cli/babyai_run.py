"""The work of `robotask babyai`, once its options are read: the levels checked, the episodes played, the results."""

from __future__ import annotations

import json
import os
from functools import partial
from pathlib import Path

from rich import box
from rich.console import Console
from rich.table import Table

from robotask.cli.errors import UsageError
from robotask.cli.options import EPISODES_PER_JOB, check_output_dir, check_output_file
from robotask.cli.options import backend as current_backend
from robotask.cli.progress import progress_bar
from robotask.cli.report import babyai_plot
from robotask.cli.text import shown
from robotask.core.artifacts import atomic_write_text
from robotask.core.loop.agent import Agent
from robotask.core.loop.babyai import ALL_LEVELS, LEVELS, STRICT_LEVELS, as_json, check_level, run, summary


def play(
    levels: list[str] | None,
    all_levels: bool,
    observe: str,
    episodes: int,
    seed: int,
    json_file: Path | None,
    plots: Path | None,
    models: Path | None,
    jobs: int | None = None,
    strict: bool = False,
    one_room: bool = False,
) -> None:
    """Check the levels and the outputs, play the episodes under a progress bar (in ``jobs`` processes; default:
    the machine's cores, one per :data:`EPISODES_PER_JOB` episodes at most), then print the table and write the
    JSON and the plots asked for."""
    if all_levels and levels:
        raise UsageError("give levels or --all, not both")
    if (strict or one_room) and not all_levels:
        flag = "--strict" if strict else "--one-room"
        raise UsageError(f"{flag} goes with --all (or name the levels to play)")
    if strict and one_room:
        raise UsageError("give --strict or --one-room, not both")
    every = STRICT_LEVELS if strict else ALL_LEVELS if observe == "view" and not one_room else LEVELS
    names = list(every) if all_levels else list(levels or [])
    if not names:
        raise UsageError("name at least one level (e.g. GoToLocal), or give --all")
    names = [check_level(name, observe) for name in names]  # unknown, or not one the agent can play: refused now
    if json_file is not None:
        check_output_file(json_file, "--json")
    if plots is not None:
        check_output_dir(plots, "--plots")

    screen = Console()
    make_agent = partial(Agent.for_world, "two", models, backend=current_backend())
    jobs = jobs or max(1, min(os.cpu_count() or 1, episodes * len(names) // EPISODES_PER_JOB))
    agent = make_agent() if jobs == 1 else None  # else each worker loads its own
    with progress_bar(Console(stderr=True), transient=True) as bar:
        task = bar.add_task("episodes", total=episodes * len(names))
        results = run(
            agent,
            names,
            episodes,
            seed,
            lambda level, ep: bar.update(task, advance=1, description=level),
            observe,
            jobs,
            make_agent,
        )
    screen.print(_table([summary(eps) for eps in results.values()], seed, episodes, observe))
    screen.print(COLUMNS_EXPLAINED)
    if json_file is not None:
        json_file.parent.mkdir(parents=True, exist_ok=True)  # checked before the episodes: it can be made
        atomic_write_text(json_file, json.dumps(as_json(results), indent=1) + "\n")
        screen.print(f"wrote {shown(json_file)}")
    if plots is not None:
        screen.print(f"wrote {shown(babyai_plot(results, plots))}")


COLUMNS_EXPLAINED = (
    "success: episodes the level's own reward judged done; bot: minigrid's BabyAIBot on the same seeds; steps, bot "
    "steps: mean steps on the episodes both solved; vs best: steps over the shortest path (pick up and go to, where "
    "the planner knows it); refused: missions not carried out, by reason (not generated: seeds minigrid's generator "
    "did not build, left out of every rate); ms: mean time of a decision."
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
        parts = [", ".join(f"{k} {v}" for k, v in r["refused"].items())]
        parts += [
            f"{what} {r[key]}"
            for what, key in (("failed", "failed_after_acting"), ("not generated", "not_generated"))
            if r[key]
        ]
        refused = "; ".join(p for p in parts if p) or "-"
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
