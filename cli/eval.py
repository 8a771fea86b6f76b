"""`robotask eval`: the thesis' experiments with a simulated user, as tables, JSON, plots and a report."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console, Group
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table
from rich.text import Text

from robotask.cli.errors import CommandError, UsageError, guarded
from robotask.cli.options import (
    BACKEND_OPT,
    PATH,
    AmbiguityName,
    BackendName,
    DistName,
    Distractors,
    EvalRuleName,
    EvalStrategyName,
    EvalVerbName,
    PicksName,
    Room,
    SettingName,
    SuiteName,
    World,
    WorldName,
    check_output_dir,
    check_output_file,
    check_world,
    path_option,
    refuse_with,
    value,
    world_spec,
)
from robotask.cli.text import shown
from robotask.core.artifacts import atomic_write_text
from robotask.core.attributes import vocabulary
from robotask.core.rules import DEFAULT_HALF_LIFE, check_half_life, check_risk, rule_class
from robotask.core.spec import DISTRIBUTIONS, MAX_SEED, SETTINGS
from robotask.core.strategies import learns_profile
from robotask.core.thesis import thesis_accuracy

MAX_EPISODES, MAX_RUNS, MAX_POPULATION = 1_000_000, 10_000, 10_000
"""What an evaluation can be asked for: beyond these a run would take days (or overflow an array), so it is refused."""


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


def _fields(row, dists: dict) -> dict[str, str]:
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
            f"{f['world']} · {f['strategy']} · rule {f['rule']} · setting {f['setting']} · "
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


def show_rows(screen: Console, title: str, rows: list[tuple[object, dict]]) -> None:
    """The table where the terminal is wide enough for it whole, else one block per row: never a cut cell."""
    table = _table(title, rows)
    if screen.measure(table, options=screen.options.update(max_width=100_000)).maximum <= screen.width:
        screen.print(table)
    else:
        screen.print(_cards(title, rows))


@guarded
def eval_(
    ctx: typer.Context,
    world: WorldName = World,
    room: int = Room,
    distractors: int = Distractors,
    strategy: list[EvalStrategyName] = typer.Option(
        [EvalStrategyName("q")],
        "--strategy",
        metavar="<baseline|r|r+q|q|up|up+q>",
        help="Repeat for several rows. baseline: the full description, never ambiguous (Table 4.1); r: a random "
        "candidate, after a wrong pickup another; r+q: random, then ask after a wrong pickup; q: ask upfront; up: "
        "the profile only; up+q: the profile when its rule allows, else ask.",
    ),
    setting: list[SettingName] = typer.Option(
        [SettingName("2")],
        "--setting",
        metavar="<random|1|2|3|4>",
        help="Distractors (repeat for several): random, or 1-4 = at least that many distractors share the wanted "
        "object's value of the ambiguity class.",
    ),
    ambiguity: AmbiguityName = typer.Option(
        AmbiguityName("all"),
        "--ambiguity",
        help="The class the instruction names and the distractors share (the others are left open); all: each class of "
        "the world in turn, combined with equal weight.",
    ),
    colour_dist: DistName = typer.Option(
        None,
        "--colour-dist",
        show_default=False,
        help="The simulated user's colour preferences (thesis Table 4.4); default uniform.",
    ),
    type_dist: DistName = typer.Option(
        None,
        "--type-dist",
        show_default=False,
        help="The simulated user's type preferences (thesis Table 4.4); default uniform.",
    ),
    material_dist: DistName = typer.Option(
        None, "--material-dist", show_default=False, help="The simulated user's material preferences; default uniform."
    ),
    preferences: Path = path_option("--preferences", "FILE", "TOML file with one table of probabilities per class."),
    episodes: int = typer.Option(
        100,
        "--episodes",
        metavar="N",
        max=MAX_EPISODES,
        help="Counted episodes per run and ambiguity class: with --ambiguity all (the default) each class of the world "
        "gets N, so a two-attribute run has 2N.",
    ),
    runs: int = typer.Option(
        10, "--runs", metavar="N", max=MAX_RUNS, help="Runs (mean and standard deviation over runs)."
    ),
    init_episodes: int = typer.Option(
        60,
        "--init-episodes",
        metavar="N",
        max=MAX_EPISODES,
        help="Uncounted profile-learning episodes before each up/up+q run.",
    ),
    seed: int = typer.Option(
        0, "--seed", metavar="N", min=0, max=MAX_SEED, help="Seed (the same seed gives the same JSON, byte for byte)."
    ),
    translator: bool = typer.Option(
        False, "--translator", help="Natural-language instructions and answers through the shipped translator."
    ),
    outside: bool = typer.Option(
        False,
        "--outside-phrasing",
        help="With --translator: phrase requests and answers with a second generator kept out of the translator's "
        "training (default: corpus-like wordings, the thesis' Table 4.7).",
    ),
    json_file: Path = path_option("--json", "FILE", "Write the rows as a JSON list to this file."),
    plots: Path = path_option("--plots", "DIR", "Write PNG figures into this folder (needs the 'plots' extra)."),
    rule: EvalRuleName = typer.Option(
        EvalRuleName("thesis"),
        "--rule",
        help="up/up+q: 'thesis' (the threshold rule: the thesis' tables), 'risk' (pick only when the posterior says "
        "the "
        "pick is right with probability >= 1 - risk) or 'oracle' (the risk rule on the simulated user's true "
        "distribution: the fewest questions any rule can ask at that risk).",
    ),
    risk: float = typer.Option(
        0.05, "--risk", metavar="R", help="The risk of --rule risk|oracle, strictly between 0 and 1."
    ),
    half_life: float = typer.Option(
        None,
        "--half-life",
        metavar="N",
        min=0.0,
        help="--rule risk: interactions after which a choice counts half (0: never forget; default 30).",
    ),
    population: int = typer.Option(
        0,
        "--population",
        metavar="N",
        min=0,
        max=MAX_POPULATION,
        help="Draw each run's user and N others from a population sharing the row's tendency; the others' pooled "
        "counts "
        "are the new user's prior.",
    ),
    population_prior: bool = typer.Option(
        True,
        "--population-prior/--no-population-prior",
        help="With --population: start from the pooled prior, or from the uniform one (same users).",
    ),
    switch_at: int = typer.Option(
        None,
        "--switch-at",
        metavar="K",
        min=0,
        max=MAX_EPISODES,
        help="Counted episode at which the simulated user's taste changes (each class's probabilities move one value "
        "along).",
    ),
    picks: PicksName = typer.Option(
        None,
        "--picks",
        show_default=False,
        help="A pick the words left open: 'confirm' asks the simulated user (the thesis' protocol), 'say' says it and "
        "lets the user correct a wrong one, as say and chat do (default: confirm under --rule thesis, say under "
        "risk and oracle).",
    ),
    verb: EvalVerbName = typer.Option(
        EvalVerbName("pick-up"),
        "--verb",
        help="What the simulated user asks for: 'pick-up' (the thesis' experiments) or 'go-to' (the same experiments "
        "with go to: done when the robot faces the wanted object).",
    ),
    suite: SuiteName = typer.Option(
        None,
        "--suite",
        show_default=False,
        help="'thesis': every table of the thesis (thesis rule); 'beyond': calibration, cold start and drift of the "
        "risk rule; each with a markdown report (into --out).",
    ),
    out: Path = typer.Option(
        Path("eval-report"), "--out", metavar="DIR", parser=PATH, help="Folder of the --suite report."
    ),
    models: Path = path_option("--models", "DIR", "Folder with values-<world> and translator-<world>."),
    backend: BackendName = BACKEND_OPT,  # noqa: ARG001 (applied by its callback)
) -> None:
    """Run the thesis' experiments through the same interaction loop people use, with a simulated user who knows
    the wanted object (drawn from its preferences) and answers truthfully.

    A row is one strategy in one setting: each episode samples a scene whose distractors share the wanted
    object's value of the ambiguity class, and the instruction names only that value, so the words fit several
    objects; the strategy resolves that. The baseline names the whole object and is never ambiguous.

    \b
    Columns:
      accuracy     episodes that end holding the wanted object
                   (± the standard deviation over runs, with several runs)
      thesis, Δ    the thesis' figure for this row (its table) and ours minus it
      steps        environment steps per episode
      optimal      the planner's shortest path to the wanted object
      questions    clarifying questions per episode
      wrong        pickups of an object that was not wanted, per episode
      first pick   episodes whose first pickup was the wanted object
      confirm      picks read back for the user to accept, per episode
                   (not counted among the questions)
      transl. err  instructions or answers the translator could not read
      rejected     (--translator) episodes whose instruction was rejected
      read back    (--translator) episodes whose instruction was read back to
                 confirm

    \b
    Examples:
      robotask eval --strategy q --setting 2
      robotask eval --strategy up+q --colour-dist skewed --type-dist skewed \\
          --rule risk --risk 0.05
      robotask eval --suite thesis --runs 10 --out eval-report
      robotask eval --suite beyond --out eval-beyond
      robotask eval --room 8 --distractors 8 --strategy baseline --strategy q \\
          --setting 2
    """

    world = check_world(world)
    strategy, setting = [value(x) for x in strategy], [value(x) for x in setting]
    ambiguity, rule, suite = value(ambiguity), value(rule), value(suite)
    _check_rows(strategy, setting, episodes, runs, init_episodes)
    if suite is not None:
        refuse_with(
            ctx,
            (
                "strategy",
                "setting",
                "ambiguity",
                "colour_dist",
                "type_dist",
                "material_dist",
                "preferences",
                "init_episodes",
                "translator",
                "outside",
                "rule",
                "risk",
                "half_life",
                "population",
                "population_prior",
                "switch_at",
                "json_file",
                "plots",
                "picks",
                "verb",
            ),
            f"with --suite {suite}, which runs its own rows (its report and plots go into --out)",
        )
    elif not rule_class(rule).has_risk:
        refuse_with(ctx, ("risk", "half_life"), f"by --rule {rule} (give --rule risk or oracle)")
    if suite not in (None, "thesis", "beyond"):
        raise UsageError(f"unknown suite {suite!r}: choose 'thesis' or 'beyond'")
    the_rule = rule_class(rule)
    check_risk(risk)
    half_life = check_half_life(
        half_life if half_life is not None else (DEFAULT_HALF_LIFE if the_rule.forgets else 0.0)
    )
    if not the_rule.thesis_protocol and any(not learns_profile(s) for s in strategy) and not suite:
        raise UsageError(f"--rule {rule} applies to the strategies up and up+q")
    dists = _dists(
        world, suite, {"colour": value(colour_dist), "type": value(type_dist), "material": value(material_dist)}
    )
    _check_outputs(world, ambiguity, suite, preferences, dists, json_file, plots, out)
    spec = world_spec(world, room, distractors)
    _check_spec(spec, setting, suite)
    if suite == "thesis":
        from robotask.core.loop.evaluation import thesis_configs

        experiments = thesis_configs(episodes, runs, init_episodes, seed)
    elif suite == "beyond":
        from robotask.core.loop.evaluation import beyond_configs

        experiments = beyond_configs(episodes, runs, seed, half_life if the_rule.forgets else DEFAULT_HALF_LIFE)
    else:
        from robotask.core.loop.evaluation import EvalConfig

        experiments = [
            (
                "",
                EvalConfig(
                    world=world,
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
    models_of = _Models(models)
    results = _run(experiments, models_of, preferences)
    _report(results, suite, out, json_file, plots, models_of)


def _check_rows(strategy: list[str], setting: list[str], episodes: int, runs: int, init_episodes: int) -> None:
    """The rows asked for exist and their size is within bounds."""
    from robotask.core.loop.evaluation import EVAL_STRATEGIES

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


def _dists(world: str, suite: str | None, given: dict[str, str | None]) -> dict[str, str]:
    """The simulated user's distribution per class that was given (the others are uniform)."""

    dists = {k: v for k, v in given.items() if v}
    for k, v in dists.items():
        if v not in DISTRIBUTIONS:
            raise UsageError(f"--{k}-dist must be {' or '.join(repr(d) for d in DISTRIBUTIONS)}, not {v!r}")
    if "material" in dists and world == "two" and not suite:
        raise UsageError("the two-attribute world has no material")
    return dists


def _check_outputs(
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
    from robotask.core.loop.evaluation import preferences as load_preferences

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
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise UsageError("plots need matplotlib: pip install 'robotask[plots]'") from None


def _check_spec(spec, setting: list[str], suite: str | None) -> None:
    """The room can hold each setting's distractors; a suite runs the thesis' room."""
    from robotask.core.world import check_setting

    if suite and not spec.is_thesis_room:
        raise UsageError("--suite runs the thesis' 5x5 room: leave out --room and --distractors")
    for x in setting:
        check_setting(spec, x, "type")  # SceneError: bad input (exit 2)


class _Models:
    """The shipped (or --models) artifacts, each loaded once."""

    def __init__(self, models: Path | None) -> None:
        self.models, self.loaded = models, {}

    def values(self, world: str):
        if ("v", world) not in self.loaded:
            from robotask.cli.models import load_values

            self.loaded[("v", world)] = load_values(world, self.models)
        return self.loaded[("v", world)]

    def served(self, spec):
        """One value-functions object per world served (its cache of recurrences is shared by the episodes)."""
        if ("s", spec) not in self.loaded:
            self.loaded[("s", spec)] = self.values(spec.world).serving(spec)
        return self.loaded[("s", spec)]

    def translator(self, world: str):
        if ("t", world) not in self.loaded:
            from robotask.cli.models import load_translator

            self.loaded[("t", world)] = load_translator(world, self.models)
        return self.loaded[("t", world)]


def _run(experiments: list, models: _Models, preferences: Path | None) -> list[tuple[str, object, dict]]:
    """Every row's episodes under one progress bar: (table, row, the simulated user's distributions) per row."""
    from robotask.core.loop.evaluation import episode_count, run_experiments

    console = Console(stderr=True)
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
    ) as bar:
        task = bar.add_task("episodes", total=sum(episode_count(c) for _, c in experiments))
        rows = run_experiments(
            [cfg for _, cfg in experiments],
            lambda env: models.served(env.world_spec),
            models.translator,
            preferences,
            lambda: bar.advance(task),
        )
    return [(table, row, cfg.dists) for (table, cfg), row in zip(experiments, rows)]


def _report(
    results: list, suite: str | None, out: Path, json_file: Path | None, plots: Path | None, models: _Models
) -> None:
    """The tables on stdout, then the JSON, the suite's report and the plots asked for."""
    import sys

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
        from robotask.cli.report import write_beyond_report, write_report

        _write_atomic(out / "results.json", payload)
        (write_report if suite == "thesis" else write_beyond_report)(out, results)
        screen.print(f"wrote the report to {shown(out / 'report.md')}")
    if plots is not None:
        from robotask.cli.report import write_plots

        for name in write_plots(plots, results, {w: models.values(w) for w in {r.world for _, r, _ in results}}):
            screen.print(f"wrote {shown(name)}")
