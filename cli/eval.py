"""`robotask eval`: the thesis' experiments with a simulated user, as tables, JSON, plots and a report."""

from __future__ import annotations

from pathlib import Path

import typer

from robotask.cli.errors import UsageError, guarded
from robotask.cli.options import (
    BACKEND_OPT,
    MAX_EPISODES,
    MAX_POPULATION,
    MAX_RUNS,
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
    check_world,
    path_option,
    refuse_with,
    value,
    world_spec,
)
from robotask.core.rules import DEFAULT_HALF_LIFE, check_half_life, check_risk, rule_class
from robotask.core.spec import MAX_SEED
from robotask.core.strategies import learns_profile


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
    models: Path = path_option(
        "--models", "DIR", "Folder with values-<world> and translator-<world> (and doors-<world>, if its own)."
    ),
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
    from robotask.cli import eval_run as run  # the loop, the worlds and the models: off `eval --help`

    world = check_world(world)
    strategy, setting = [value(x) for x in strategy], [value(x) for x in setting]
    ambiguity, rule, suite = value(ambiguity), value(rule), value(suite)
    run.check_rows(strategy, setting, episodes, runs, init_episodes)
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
    dists = run.dists(
        world, suite, {"colour": value(colour_dist), "type": value(type_dist), "material": value(material_dist)}
    )
    run.check_outputs(world, ambiguity, suite, preferences, dists, json_file, plots, out)
    spec = world_spec(world, room, distractors)
    run.check_spec(spec, setting, suite)
    experiments = run.experiments(
        suite=suite,
        episodes=episodes,
        runs=runs,
        init_episodes=init_episodes,
        seed=seed,
        the_rule=the_rule,
        half_life=half_life,
        spec=spec,
        strategy=strategy,
        setting=setting,
        ambiguity=ambiguity,
        translator=translator,
        outside=outside,
        dists=dists,
        population=population,
        population_prior=population_prior,
        switch_at=switch_at,
        picks=picks,
        verb=verb,
        risk=risk,
    )
    models_of = run.Models(models)
    results = run.rows(experiments, models_of, preferences)
    run.report(results, suite, out, json_file, plots, models_of)
