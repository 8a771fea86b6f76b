"""`robotask say` and `robotask chat`: one instruction, or several in a row, with a person (or a script)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from robotask.cli.errors import UsageError, guarded
from robotask.cli.options import (
    BACKEND_OPT,
    PLAIN_OPT,
    PROFILES_OPT,
    BackendName,
    Distractors,
    Room,
    RuleName,
    StrategyName,
    World,
    WorldName,
    path_option,
    value,
    world_spec,
)
from robotask.core.errors import check_text
from robotask.core.spec import MAX_SEED
from robotask.profiles.preferences import resolve_settings
from robotask.profiles.store import ProfileStore, check_user

if TYPE_CHECKING:
    from robotask.profiles.preferences import AskSettings

USER_OPT = typer.Option(..., "--user", "-u", metavar="NAME", help="Whose preferences to use and update.")
STRATEGY_OPT = typer.Option(
    StrategyName("up+q"),
    "--strategy",
    help="How to resolve ambiguity: r random pick, r+q random then ask, q ask upfront, up the profile only, up+q the "
    "profile when its rule allows, else ask.",
)
MODELS_OPT = path_option(
    "--models",
    "DIR",
    "Folder with values-<world> and translator-<world>, and doors-<world> if its own (default: shipped).",
)
CHECKPOINT_OPT = path_option("--checkpoint", "DIR", "A local pretrained T5 checkpoint to translate with.")


def _store(profiles_dir: Path | None, user: str):
    """The profile store, checked before any work: a valid name, a readable profile, a folder we can write in."""
    check_user(user)
    store = ProfileStore(profiles_dir)
    store.load(user, "two")  # refuse a corrupt profile before anything happens
    store.check_writable()
    return store


RULE_OPT = typer.Option(
    None,
    "--rule",
    show_default=False,
    help="When the profile picks without asking: 'risk' (only when it is right with probability >= 1 - risk; the "
    "default) or 'thesis' (the thesis' threshold rule).",
)
RISK_OPT = typer.Option(
    None,
    "--risk",
    metavar="R",
    help="The risk rule's bound on a wrong pick, strictly between 0 and 1 (default: the profile's setting, else 0.05).",
)
HALF_LIFE_OPT = typer.Option(
    None,
    "--half-life",
    metavar="N",
    min=0.0,
    help="Interactions after which a choice counts half (0: never forget; default: the profile's setting, else 30).",
)
VERBOSE_OPT = typer.Option(
    False,
    "--verbose",
    "-v",
    help="Also show the expression robotask understood, over base tasks, and the translator's confidence.",
)
POPULATION_OPT = typer.Option(
    True,
    "--population-prior/--no-population-prior",
    help="Start a new user from what the other users of the profile folder choose (pooled), or from a uniform prior.",
)


def _settings(
    store: ProfileStore,
    user: str,
    rule: str | None,
    risk: float | None,
    half_life: float | None,
    population_prior: bool,
) -> AskSettings:
    return resolve_settings(store.settings(user), rule, risk, half_life, population_prior)


@guarded
def say(
    text: str = typer.Argument(..., metavar="TEXT", help='The instruction, e.g. "pick up the ball".'),
    user: str = USER_OPT,
    world: WorldName = World,
    room: int = Room,
    distractors: int = Distractors,
    seed: int = typer.Option(
        None, "--seed", "-s", metavar="N", min=0, max=MAX_SEED, help="Scene seed (default: random)."
    ),
    strategy: StrategyName = STRATEGY_OPT,
    answer: list[str] = typer.Option(
        [], "--answer", "-a", metavar="TEXT", help="An answer to the next question (repeat, in order)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object with the whole interaction."),
    verbose: bool = VERBOSE_OPT,
    rule: RuleName = RULE_OPT,
    risk: float = RISK_OPT,
    half_life: float = HALF_LIFE_OPT,
    population_prior: bool = POPULATION_OPT,
    plain: bool = PLAIN_OPT,
    profiles_dir: Path = PROFILES_OPT,
    models: Path = MODELS_OPT,
    checkpoint: Path = CHECKPOINT_OPT,
    backend: BackendName = BACKEND_OPT,  # noqa: ARG001 (applied by its callback)
) -> None:
    """Tell the robot what to do in a new scene (pick up, go to, put next to): it shows the scene, what it
    understood, asks when your words fit more than one object or anchor (unless your profile knows what you
    like), acts, and saves your profile.

    Answers come from --answer (in order), else from stdin when it is not a terminal, else from a prompt.

    \b
    Examples:
      robotask say "pick up the ball" --user alice
      robotask say "pick up the key" --user alice --seed 3 --answer red
      robotask say "go to the ball" --user alice --seed 25 --answer blue
      robotask say "put the red ball next to the box" --user alice --seed 25
      robotask say "the key on your left" --user bob --json --rule thesis
      robotask say "pick up the blue key" --user alice --room 12 --seed 4
    """
    spec = world_spec(world, room, distractors)
    world = spec.world
    strategy, rule = value(strategy), value(rule)
    check_text(text, "the instruction")
    for a in answer:
        check_text(a, "an --answer")
    if not text.strip():
        raise UsageError('the instruction is empty: say what to pick up, e.g. "pick up the ball"')
    store = _store(profiles_dir, user)
    settings = _settings(store, user, rule, risk, half_life, population_prior)
    from robotask.cli.conversation import say_once  # the world, the loop and the models: off `say --help`

    say_once(
        text=text,
        user=user,
        spec=spec,
        seed=seed,
        strategy=strategy,
        answer=answer,
        as_json=as_json,
        verbose=verbose,
        plain=plain,
        store=store,
        settings=settings,
        models=models,
        checkpoint=checkpoint,
    )
