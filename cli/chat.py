"""`robotask chat`: several requests in a row with a person (or a script) in one scene that goes on (the robot
keeps what it holds) until 'new'; a pick said rather than asked about can be corrected at the next prompt."""

from __future__ import annotations

from pathlib import Path

import typer

from robotask.cli.errors import guarded
from robotask.cli.options import (
    BACKEND_OPT,
    PLAIN_OPT,
    BackendName,
    Distractors,
    Room,
    RuleName,
    StrategyName,
    World,
    WorldName,
    value,
    world_spec,
)
from robotask.cli.say import (
    CHECKPOINT_OPT,
    HALF_LIFE_OPT,
    MODELS_OPT,
    POPULATION_OPT,
    PROFILES_OPT,
    RISK_OPT,
    RULE_OPT,
    STRATEGY_OPT,
    USER_OPT,
    VERBOSE_OPT,
    _settings,
    _store,
)
from robotask.core.spec import MAX_SEED


@guarded
def chat(
    user: str = USER_OPT,
    world: WorldName = World,
    room: int = Room,
    distractors: int = Distractors,
    seed: int = typer.Option(
        None, "--seed", "-s", metavar="N", min=0, max=MAX_SEED, help="Seed of the first scene (later scenes follow it)."
    ),
    strategy: StrategyName = STRATEGY_OPT,
    rule: RuleName = RULE_OPT,
    risk: float = RISK_OPT,
    half_life: float = HALF_LIFE_OPT,
    population_prior: bool = POPULATION_OPT,
    plain: bool = PLAIN_OPT,
    verbose: bool = VERBOSE_OPT,
    profiles_dir: Path = PROFILES_OPT,
    models: Path = MODELS_OPT,
    checkpoint: Path = CHECKPOINT_OPT,
    backend: BackendName = BACKEND_OPT,  # noqa: ARG001 (applied by its callback)
) -> None:
    """Several requests in a row, in one scene that goes on (the robot keeps what it holds) until you type 'new':
    pick up, go to, put next to, drop; 'help' lists what you can say; 'quit' or Ctrl-D leaves. The profile is
    saved after every request.

    \b
    Examples:
      robotask chat --user alice
      robotask chat --user alice --world three --seed 5
      robotask chat --user alice --room 8
    """
    spec = world_spec(world, room, distractors)
    store = _store(profiles_dir, user)
    settings = _settings(store, user, value(rule), risk, half_life, population_prior)
    from robotask.cli.conversation import Chat  # the world, the loop and the models: off `chat --help`

    Chat(spec, store, user, settings, value(strategy), seed, plain, verbose, models, checkpoint).run()
