"""The work of `robotask eval`, once its options are read: the rows, their episodes, the tables and the reports."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console, Group
from rich.table import Table
from rich.text import Text

from robotask.cli.errors import CommandError, UsageError
from robotask.cli.models import load_translator, load_values
from robotask.cli.options import MAX_EPISODES, check_output_dir, check_output_file, value
from robotask.cli.progress import progress_bar
from robotask.cli.report import write_beyond_report, write_plots, write_report
from robotask.cli.text import shown
from robotask.core.artifacts import atomic_write_text
from robotask.core.attributes import vocabulary
from robotask.core.loop.evaluation import (
    EVAL_STRATEGIES,
    EvalConfig,
    beyond_configs,
    episode_count,
    run_experiments,
    thesis_configs,
)
from robotask.core.loop.evaluation import preferences as load_preferences
from robotask.core.rules import DEFAULT_HALF_LIFE, Rule, rule_class
from robotask.core.spec import DISTRIBUTIONS, SETTINGS, WorldSpec
from robotask.core.strategies import learns_profile
from robotask.core.thesis import thesis_accuracy
from robotask.core.world import check_setting

if TYPE_CHECKING:
    from robotask.core.language.model import Translator
    from robotask.core.loop.evaluation import Row
    from robotask.core.values import ValueFunctions


def _write_atomic(path: Path, text: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, text)
    except OSError as exc:
        raise CommandError(f"cannot write {path}: {exc.strerror or exc}") from None


COLUMNS = (
    "world",
    "strategy",
    "rule",
    "setting",
    "ambiguity",
    "simulated user",
    "accuracy",
    "thesis",
    "Δ",
    "steps",
    "optimal steps",
    "questions",
    "wrong pickups",
    "first pick right",
    "confirmations",
    "translation errors",
    "rejected",
    "read back",
)
LEFT_COLUMNS = ("world", "strategy", "rule", "ambiguity", "simulated user", "thesis")


def _fields(row: Row, dists: dict) -> dict[str, str]:
    """One row of results as the words and numbers shown, by column (the table and the narrow layout share them)."""
    the_rule = rule_class(row.rule)
    thesis_row = the_rule.thesis_protocol and row.room == 5 and row.verb == "pick up"
    ref = thesis_accuracy(row.world, row.strategy, row.setting, row.translator, dists) if thesis_row else None
    spread = f" ± {row.accuracy_std:.1%}" if row.runs > 1 else ""
    rule = the_rule.label(row.risk, row.half_life)
    rule += ", pooled prior" if row.prior == "population" else ""
    values = (
        row.world + ("" if row.room == 5 else f" {row.room}x{row.room}"),
        row.strategy + (" +T5" if row.translator else "") + ("" if row.verb == "pick up" else f", {row.verb}"),
        rule if learns_profile(row.strategy) else "-",
        row.setting,
        row.ambiguity,
        ", ".join(f"{k} {v}" for k, v in dists.items()) or "uniform",
        f"{row.accuracy:.2%}{spread}",
        f"{ref[0]:.2%} (Table {ref[1]})" if ref else "-",
        f"{row.accuracy - ref[0]:+.2%}" if ref else "-",
        f"{row.env_steps:.2f}",
        f"{row.optimal_steps:.2f}",
        f"{row.questions:.3f}",
        f"{row.wrong_pickups:.3f}",
        f"{row.first_pick_accuracy:.1%}",
        f"{row.confirmations:.2f}",
        f"{row.translation_errors:.2f}",
        f"{row.rejections:.1%}" if row.translator else "-",
        f"{row.reading_confirmations:.1%}" if row.translator else "-",
    )
    return dict(zip(COLUMNS, values))


def _table(title: str, rows: list[tuple[object, dict]]) -> Table:
    table = Table(title=title, title_justify="left")
    for col in COLUMNS:
        table.add_column(col, justify="left" if col in LEFT_COLUMNS else "right", no_wrap=True)
    for row, dists in rows:
        table.add_row(*_fields(row, dists).values())
    return table


def _cards(title: str, rows: list[tuple[object, dict]]):
    """The rows for a terminal too narrow for the table: one block per row, every number named beside it."""
    parts = [Text(title, style="bold")]
    for row, dists in rows:
        f = _fields(row, dists)
        thesis = f"   thesis {f['thesis']}, Δ {f['Δ']}" if f["thesis"] != "-" else ""
        lines = [
            f"{f['world']} · {f['strategy']} · "
            + (f"rule {f['rule']}" if f["rule"] != "-" else "no profile")
            + f" · setting {f['setting']} · "
            f"ambiguity {f['ambiguity']} · "
            f""
            f"user {f['simulated user']}",
            f"  accuracy {f['accuracy']}{thesis}",
            f"  steps {f['steps']} (optimal {f['optimal steps']})   questions {f['questions']}   wrong pickups "
            f"{f['wrong pickups']}",
            f"  first pick right {f['first pick right']}   confirmations {f['confirmations']}",
        ]
        if f["rejected"] != "-":
            lines.append(
                f"  translation errors {f['translation errors']}   rejected {f['rejected']}   read back "
                f"{f['read back']}"
            )
        parts.append(Text("\n".join(lines)))
    return Group(*parts)


SETTING_COLUMNS = ("world", "strategy", "rule", "setting", "ambiguity", "simulated user")
RESULT_COLUMNS = {
    "accuracy": "accuracy",
    "thesis": "thesis",
    "Δ": "Δ",
    "steps": "steps",
    "optimal steps": "optimal",
    "questions": "questions",
    "wrong pickups": "wrong",
    "first pick right": "first right",
    "confirmations": "confirms",
}
"""The results' columns of the split tables, by the full table's name: the short header each is shown under."""
TRANSLATION_COLUMNS = {"translation errors": "T5 errors", "rejected": "rejected", "read back": "read back"}
SPLIT_LEGEND = (
    "#: the row of the first table; thesis: the thesis' figure (its table); Δ: accuracy minus it; steps, optimal: "
    "mean steps per episode and the shortest; questions, wrong (pickups of another object): per episode; first "
    "right: episodes whose first pickup was the wanted object; confirms: picks read back for the user to accept, per "
    "episode; rule -: the strategy keeps no profile."
)
TRANSLATION_LEGEND = (
    "T5 errors: answers the translator could not read, per episode; rejected: episodes whose request it rejected (or "
    "whose reading the user turned down); read back: episodes whose request was read back for confirmation."
)


def _split_tables(title: str, rows: list[tuple[object, dict]]) -> list[Table]:
    """The table as two (three with the translator's columns) narrower ones, joined by the row's number."""
    fields = [_fields(row, dists) for row, dists in rows]
    parts = [(f"{title}: rows", {c: c for c in SETTING_COLUMNS}), (f"{title}: results", RESULT_COLUMNS)]
    if any(f["rejected"] != "-" for f in fields):
        parts.append((f"{title}: translation", TRANSLATION_COLUMNS))
    tables = []
    for name, columns in parts:
        table = Table(title=name, title_justify="left")
        table.add_column("#", justify="right", no_wrap=True)
        for col, header in columns.items():
            table.add_column(header, justify="left" if col in LEFT_COLUMNS else "right", no_wrap=True)
        for i, f in enumerate(fields, 1):
            table.add_row(str(i), *(f[c] for c in columns))
        tables.append(table)
    return tables


def _width(screen: Console, table: Table) -> int:
    return screen.measure(table, options=screen.options.update(max_width=100_000)).maximum


def show_rows(screen: Console, title: str, rows: list[tuple[object, dict]]) -> None:
    """The table where the terminal is wide enough for it whole, else the same as narrower tables joined by the
    row's number (with a legend of their short headers), else one block per row: never a cut cell."""
    table = _table(title, rows)
    if _width(screen, table) <= screen.width:
        screen.print(table)
        return
    tables = _split_tables(title, rows)
    if all(_width(screen, t) <= screen.width for t in tables):
        for t in tables:
            screen.print(t)
        screen.print(SPLIT_LEGEND + (" " + TRANSLATION_LEGEND if len(tables) > 2 else ""))
        return
    screen.print(_cards(title, rows))


def experiments(
    *,
    suite: str | None,
    episodes: int,
    runs: int,
    init_episodes: int,
    seed: int,
    the_rule: type[Rule],
    half_life: float,
    spec: WorldSpec,
    strategy: list[str],
    setting: list[str],
    ambiguity: str,
    translator: bool,
    outside: bool,
    dists: dict[str, str],
    population: int,
    population_prior: bool,
    switch_at: int | None,
    picks: Any,
    verb: Any,
    risk: float,
) -> list[tuple[str, EvalConfig]]:
    """The rows to run: a suite's, else one per strategy and setting asked for (table name, config)."""
    if suite == "thesis":
        return thesis_configs(episodes, runs, init_episodes, seed)
    elif suite == "beyond":
        return beyond_configs(episodes, runs, seed, half_life if the_rule.forgets else DEFAULT_HALF_LIFE)
    else:
        return [
            (
                "",
                EvalConfig(
                    world=spec.world,
                    room=spec.room,
                    distractors=spec.distractors,
                    strategy=s,
                    setting=x,
                    ambiguity=ambiguity,
                    episodes=episodes,
                    runs=runs,
                    init_episodes=init_episodes,
                    seed=seed,
                    translator=translator or outside,
                    dists=dict(dists),
                    phrasing="outside" if outside else "corpus",
                    rule=the_rule.name,
                    risk=risk,
                    half_life=half_life if the_rule.forgets else 0.0,
                    population=population,
                    population_prior=population_prior,
                    switch_at=switch_at,
                    confirm_picks=None if picks is None else value(picks) == "confirm",
                    verb=value(verb).replace("-", " "),
                ),
            )
            for s in strategy
            for x in setting
        ]


def check_rows(strategy: list[str], setting: list[str], episodes: int, runs: int, init_episodes: int) -> None:
    """The rows asked for exist and their size is within bounds."""
    for s in strategy:
        if s not in EVAL_STRATEGIES:
            raise UsageError(f"unknown strategy {s!r}: choose from {', '.join(EVAL_STRATEGIES)}")
    for s in setting:
        if s not in SETTINGS:
            raise UsageError(f"unknown setting {s!r}: choose from {', '.join(SETTINGS)}")
    if episodes <= 0 or runs <= 0 or init_episodes < 0:
        raise UsageError("--episodes and --runs must be positive and --init-episodes not negative")
    if (episodes + init_episodes) * runs > MAX_EPISODES * 10:
        raise UsageError(
            f"--runs x (--episodes + --init-episodes) is {(episodes + init_episodes) * runs:,} episodes; "
            f"the limit is {MAX_EPISODES * 10:,}"
        )


def dists(world: str, suite: str | None, given: dict[str, str | None]) -> dict[str, str]:
    """The simulated user's distribution per class that was given (the others are uniform)."""
    dists = {k: v for k, v in given.items() if v}
    for k, v in dists.items():
        if v not in DISTRIBUTIONS:
            raise UsageError(f"--{k}-dist must be {' or '.join(repr(d) for d in DISTRIBUTIONS)}, not {v!r}")
    if "material" in dists and world == "two" and not suite:
        raise UsageError("the two-attribute world has no material")
    return dists


def check_outputs(
    world: str,
    ambiguity: str,
    suite: str | None,
    preferences: Path | None,
    dists: dict[str, str],
    json_file: Path | None,
    plots: Path | None,
    out: Path,
) -> None:
    """The preferences file reads, the outputs can be written, the ambiguity class exists, plots can be drawn."""
    if preferences is not None:
        load_preferences(world, dists, preferences)
    if json_file is not None:
        check_output_file(json_file, "--json")
    if plots is not None:
        check_output_dir(plots, "--plots")
    if suite:
        check_output_dir(out, "--out")
    if ambiguity != "all" and ambiguity not in vocabulary(world).class_names:
        raise UsageError(f"the {world}-attribute world has no attribute class {ambiguity!r}")
    if plots is not None or suite:
        if importlib.util.find_spec("matplotlib") is None:
            raise UsageError("plots need matplotlib: pip install 'robotask[plots]'") from None


def check_spec(spec: WorldSpec, setting: list[str], suite: str | None) -> None:
    """The room can hold each setting's distractors; a suite runs the thesis' room."""
    if suite and not spec.is_thesis_room:
        raise UsageError("--suite runs the thesis' 5x5 room: leave out --room and --distractors")
    for x in setting:
        check_setting(spec, x, "type")  # SceneError: bad input (exit 2)


class Models:
    """The shipped (or --models) artifacts, each loaded once."""

    def __init__(self, models: Path | None) -> None:
        self.models, self.loaded = models, {}

    def values(self, world: str) -> ValueFunctions:
        if ("v", world) not in self.loaded:
            self.loaded[("v", world)] = load_values(world, self.models)
        return self.loaded[("v", world)]

    def served(self, spec: WorldSpec) -> ValueFunctions:
        """One value-functions object per world served (its cache of recurrences is shared by the episodes)."""
        if ("s", spec) not in self.loaded:
            self.loaded[("s", spec)] = self.values(spec.world).serving(spec)
        return self.loaded[("s", spec)]

    def translator(self, world: str) -> Translator:
        if ("t", world) not in self.loaded:
            self.loaded[("t", world)] = load_translator(world, self.models)
        return self.loaded[("t", world)]


def rows(experiments: list, models: Models, preferences: Path | None) -> list[tuple[str, object, dict]]:
    """Every row's episodes under one progress bar: (table, row, the simulated user's distributions) per row."""
    console = Console(stderr=True)
    with progress_bar(console) as bar:
        task = bar.add_task("episodes", total=sum(episode_count(c) for _, c in experiments))
        rows = run_experiments(
            [cfg for _, cfg in experiments],
            lambda env: models.served(env.world_spec),
            models.translator,
            preferences,
            lambda: bar.advance(task),
        )
    return [(table, row, cfg.dists) for (table, cfg), row in zip(experiments, rows)]


def report(
    results: list, suite: str | None, out: Path, json_file: Path | None, plots: Path | None, models: Models
) -> None:
    """The tables on stdout, then the JSON, the suite's report and the plots asked for."""
    by_table: dict[str, list] = {}
    for table, row, d in results:
        by_table.setdefault(table, []).append((row, d))
    screen = Console(width=None if sys.stdout.isatty() else 170)
    for table, rows in by_table.items():
        title = (f"Table {table}" if suite == "thesis" else f"{table}") if table else "robotask eval"
        show_rows(screen, title, rows)
    payload = (
        json.dumps(
            [{**r.as_json(), "dists": d, **({"table": t} if t else {})} for t, r, d in results],
            indent=2,
            sort_keys=True,
        )
        + "\n"
    )
    if json_file is not None:
        _write_atomic(json_file, payload)
        screen.print(f"wrote {shown(json_file)}")
    if suite:
        _write_atomic(out / "results.json", payload)
        (write_report if suite == "thesis" else write_beyond_report)(out, results)
        screen.print(f"wrote the report to {shown(out / 'report.md')}")
    if plots is not None:
        for name in write_plots(plots, results, {w: models.values(w) for w in {r.world for _, r, _ in results}}):
            screen.print(f"wrote {shown(name)}")
