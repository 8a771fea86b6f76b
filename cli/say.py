"""`robotask say` and `robotask chat`: one instruction, or several in a row, with a person (or a script)."""

from __future__ import annotations

import json
import random
from pathlib import Path

import typer

from robotask.cli.errors import CommandError, UsageError, guarded
from robotask.cli.options import (
    BACKEND_OPT,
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
from robotask.cli.session import PLAIN_OPT, Session, load_models, make_console, make_user, scene_title, show_scene
from robotask.cli.text import one_line, shown, visible
from robotask.core.errors import NoAnswer, check_text
from robotask.core.kinds import Status
from robotask.core.spec import MAX_SEED
from robotask.profiles.preferences import resolve_settings
from robotask.profiles.store import ProfileStore, check_user

USER_OPT = typer.Option(..., "--user", "-u", metavar="NAME", help="Whose preferences to use and update.")
STRATEGY_OPT = typer.Option(
    StrategyName("up+q"),
    "--strategy",
    help="How to resolve ambiguity: r random pick, r+q random then ask, q ask upfront, up the profile only, up+q the "
    "profile when its rule allows, else ask.",
)
MODELS_OPT = path_option("--models", "DIR", "Folder with values-<world> and translator-<world> (default: shipped).")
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


def _settings(store, user, rule, risk, half_life, population_prior):

    return resolve_settings(store.settings(user), rule, risk, half_life, population_prior)


def replay_record(spec, seed: int, env_before: dict, moves: list[str]) -> dict:
    """What ``say --json`` adds so that a run can be replayed: the world, the scene's seed and layout, the moves."""
    return {**spec.as_dict(), "seed": seed, "scene": env_before, "moves": moves}


def scene_record(env) -> dict:
    """The objects and the agent's pose of the scene ``env`` shows now, in grid coordinates (the walls are 0)."""
    return {
        "agent": {"x": int(env.agent_pos[0]), "y": int(env.agent_pos[1]), "direction": int(env.agent_dir)},
        "objects": [{**o.desc.as_dict(), "x": o.pos[0], "y": o.pos[1]} for o in env.objects()],
    }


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
    console = make_console(plain, stderr=as_json, quiet=as_json)
    from robotask.core.world import PickupEnv

    env = PickupEnv(spec, observe=False)  # the loop reads the layout itself
    if seed is not None:  # the scene of that seed, on screen before the models load
        env.reset(seed=seed)
        show_scene(console, env, title=scene_title(spec, f"seed {seed}"), plain=plain)
        values, translator = load_models(console, spec, models, checkpoint, as_json or plain)
    else:  # a new scene that holds something the words fit
        values, translator = load_models(console, spec, models, checkpoint, as_json or plain)
        from robotask.core.world import reset_to_a_scene_for

        tr = translator.translate(text)
        seed = reset_to_a_scene_for(
            env,
            tr.expression if tr.ok and not tr.no_preference else None,
            random.Random(random.SystemRandom().randrange(2**63)),
        )
        show_scene(console, env, title=scene_title(spec, f"seed {seed}"), plain=plain)

    before = scene_record(env)
    user_io = make_user(answer, console)
    session = Session(
        console,
        store,
        user,
        spec,
        settings,
        strategy,
        values,
        translator,
        env,
        plain,
        verbose,
        quiet=as_json,
        seed=seed,
    )
    try:
        outcome, updated = session.turn(user_io, text, outcomes=False)
    except NoAnswer as exc:
        raise CommandError(f"{exc}; the profile is unchanged") from None
    moves = session.moves
    unused = getattr(user_io, "answers", [])
    if unused:  # known only once the interaction is over: said, not refused
        typer.echo(
            f"Warning: {len(unused)} --answer {'value was' if len(unused) == 1 else 'values were'} not needed: "
            + ", ".join(repr(visible(a)) for a in unused),
            err=True,
        )
    if not as_json:
        if outcome.status == Status.DONE:
            if not outcome.said_not_asked:  # a pick said rather than asked about was said already
                console.print(f"[bold]{shown(outcome.message)}[/]")
        else:  # a failure is one line on stderr, as every error is
            unchanged = "; the profile is unchanged" if outcome.status == Status.NO_ANSWER else ""
            typer.echo(f"Error: {visible(one_line(outcome.message.rstrip('.')))}{unchanged}", err=True)
    if not as_json and outcome.steps:
        show_scene(console, env, title="after", plain=plain)
    if as_json:
        typer.echo(json.dumps({**outcome.as_json(updated), **replay_record(spec, seed, before, moves)}))
    if outcome.status != Status.DONE:
        raise typer.Exit(1)  # the outcome was shown above (or is in the JSON)
