"""`robotask profile show|list|reset`: the learned preferences of each user."""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from robotask.cli.errors import CommandError, UsageError, guarded
from robotask.cli.household import household
from robotask.cli.options import (
    PROFILES_OPT,
    Command,
    RuleName,
    World,
    WorldName,
    check_world,
    value,
)
from robotask.cli.text import shown, visible
from robotask.profiles.preferences import beliefs, class_plans, resolve_settings
from robotask.profiles.store import ProfileStore

profile_app = typer.Typer(
    rich_markup_mode=None,
    help="Show, list, set or reset users' preference profiles.\n\n\b\nExamples:\n  robotask profile list\n  robotask "
    "profile show --user alice",
    no_args_is_help=True,
)


def _store(profiles_dir: Path | None):
    return ProfileStore(profiles_dir)


@profile_app.command("show", cls=Command, short_help="Show what robotask has learned about a user.")
@guarded
def show(
    user: str = typer.Option(..., "--user", "-u", metavar="NAME", help="Whose profile."),
    world: WorldName = World,
    rule: RuleName = typer.Option(
        None, "--rule", show_default=False, help="Explain the risk rule (the default) or the thesis rule."
    ),
    risk: float = typer.Option(
        None, "--risk", metavar="R", help="Explain with this risk (default: the profile's, else 0.05)."
    ),
    half_life: float = typer.Option(
        None, "--half-life", metavar="N", min=0.0, help="Explain with this half-life (default: the profile's, else 30)."
    ),
    population_prior: bool = typer.Option(
        True, "--population-prior/--no-population-prior", help="Include the prior pooled from the other users."
    ),
    profiles_dir: Path = PROFILES_OPT,
) -> None:
    """A table per attribute class (value, count, probability with a bar) and one line per class saying what the
    robot will do next time the choice is open in that class, and why.

    \b
    Example:
      robotask profile show --user alice --world two
    """
    world = check_world(world)
    rule = value(rule)
    store = _store(profiles_dir)
    path = store.path(user)
    profile = store.load(user, world)
    if not path.exists():
        known = store.users()
        raise CommandError(
            f"{user} has no profile in {store.dir}; "
            + (f"known users: {', '.join(known)}" if known else "no user has one yet")
        )
    settings = resolve_settings(store.settings(user), rule, risk, half_life, population_prior)
    belief = beliefs(profile, settings, household(store, world, user, settings))
    thesis = settings.ask_rule.thesis_protocol
    probs = {c: profile.probabilities(c) for c in profile.voc.class_names} if thesis else belief.probs
    console = Console()
    console.print(f"[bold]{shown(user)}[/], {world}-attribute world  [dim]{shown(path)}[/]")
    if thesis:
        console.print(
            "rule: thesis (P = f/N; picks when the lead over the next candidate is at least the class's threshold)"
        )
    else:
        forget = "never forgets" if settings.half_life == 0 else f"half-life {settings.half_life:g} interactions"
        console.print(
            f"rule: risk {settings.risk:g} (picks only when it is right with probability >= {1 - settings.risk:g}), "
            f"{forget}, prior: {'pooled from the other users' if belief.source == 'population' else 'uniform'}"
        )
    for cls in profile.voc.classes:
        n = profile.total(cls.name)
        title = f"{cls.name} (N = {n}" + (f", threshold {profile.threshold(cls.name):.2f})" if thesis else ")")
        table = Table(title=title, title_justify="left")
        table.add_column("value")
        table.add_column("count", justify="right")
        table.add_column("P", justify="right")
        table.add_column("")
        for v in cls.values:
            p = probs[cls.name][v]
            table.add_row(v, str(profile.counts[cls.name][v]), f"{p:.2f}", "█" * round(p * 20))
        console.print(table)
        prior = belief.prior.get(cls.name)
        if not thesis and prior:
            top = max(prior, key=prior.get)
            console.print(
                f"  the household prior weighs {sum(prior.values()):.2f} choices against your {n} "
                f"(most of it on {top}); it yields as your own choices grow"
            )
    if not thesis:
        for plan in class_plans(belief.probs, settings.risk):
            f = profile.counts[plan.cls][plan.favourite]
            if plan.picks:
                console.print(
                    f"next time, {plan.cls}: picks {plan.favourite} without asking, even against "
                    f"{plan.runner_up} (P({plan.favourite} rather than {plan.runner_up}) = {plan.confidence:.2f} >= "
                    f"{1 - settings.risk:g}; {f} of "
                    f"{profile.total(plan.cls)} choices)"
                )
            else:
                console.print(
                    f"next time, {plan.cls}: asks when the choice is {plan.favourite} or {plan.runner_up} "
                    f"(P({plan.favourite} rather than {plan.runner_up}) = {plan.confidence:.2f} < "
                    f"{1 - settings.risk:g}; {f} of {profile.total(plan.cls)} "
                    f"choices were {plan.favourite})"
                )


@profile_app.command("set", cls=Command, short_help="Set a user's own risk or half-life.")
@guarded
def set_(
    user: str = typer.Option(..., "--user", "-u", metavar="NAME", help="Whose profile."),
    risk: float = typer.Option(None, "--risk", metavar="R", help="The user's own risk (strictly between 0 and 1)."),
    half_life: float = typer.Option(
        None, "--half-life", metavar="N", min=0.0, help="The user's own half-life in interactions (0: never forget)."
    ),
    clear: bool = typer.Option(False, "--clear", help="Remove the user's own settings (back to the defaults)."),
    create: bool = typer.Option(
        False, "--create", help="Make a profile for a user who has none yet (else a mistyped name is refused)."
    ),
    profiles_dir: Path = PROFILES_OPT,
) -> None:
    """Set a user's own risk or half-life, used by say and chat when the option is not given.

    \b
    Examples:
      robotask profile set --user alice --risk 0.02
      robotask profile set --user alice --clear
      robotask profile set --user newcomer --risk 0.1 --create
    """
    if clear and (risk is not None or half_life is not None):
        raise UsageError("--clear removes the user's settings: give it alone, or --risk / --half-life without it")
    store = _store(profiles_dir)
    if not create and not store.path(user).exists():
        known = store.users()
        raise UsageError(
            f"{user} has no profile in {store.dir}: add --create to make one"
            + (f" (known users: {', '.join(known)})" if known else "")
        )
    if clear:
        settings = store.set_settings(user, risk=None, half_life=None)
    elif risk is None and half_life is None:
        raise UsageError("give --risk, --half-life or --clear")
    else:
        settings = store.set_settings(
            user, **{k: v for k, v in (("risk", risk), ("half_life", half_life)) if v is not None}
        )
    typer.echo(f"{user}: " + (", ".join(f"{k} = {v:g}" for k, v in settings.items()) or "default settings"))


@profile_app.command("list", cls=Command, short_help="List the users that have a profile.")
@guarded
def list_(profiles_dir: Path = PROFILES_OPT) -> None:
    """The users that have a profile.

    \b
    Example:
      robotask profile list --profiles-dir ./profiles
    """
    store = _store(profiles_dir)
    users = store.users()
    if not users:
        typer.echo(f"no profiles in {visible(store.dir)}")
        return
    for name in users:
        why = store.unreadable("two", name) or store.unreadable("three", name)
        typer.echo(name if why is None else f"{name}  (unreadable: {visible(why)})")


@profile_app.command("reset", cls=Command, short_help="Delete a user's profile.")
@guarded
def reset(
    user: str = typer.Option(..., "--user", "-u", metavar="NAME", help="Whose profile."),
    yes: bool = typer.Option(False, "--yes", "-y", help="Do not ask for confirmation."),
    profiles_dir: Path = PROFILES_OPT,
) -> None:
    """Delete a user's profile (asks first unless --yes).

    \b
    Example:
      robotask profile reset --user alice --yes
    """
    store = _store(profiles_dir)
    path = store.path(user)
    if not path.exists():
        typer.echo(f"{user} has no profile")
        return
    if not yes:
        if sys.stdin is None or sys.stdin.closed:
            raise UsageError("deleting a profile needs a confirmation and stdin is closed: add --yes")
        try:
            confirmed = typer.confirm(f"Delete the profile of {user} ({visible(path)})?", default=False)
        except (EOFError, RuntimeError):  # stdin ended before an answer (typer.Abort is raised for EOF at a prompt)
            confirmed = False
        if not confirmed:
            typer.echo("kept")
            return
    store.reset(user)
    typer.echo(f"deleted the profile of {user}")
