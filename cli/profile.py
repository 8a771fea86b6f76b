"""`robotask profile show|list|reset`: the learned preferences of each user."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from robotask.cli.errors import CommandError, guarded
from robotask.cli.options import PATH, World, check_world

profile_app = typer.Typer(help="Show, list or reset users' preference profiles.", no_args_is_help=True)
PROFILES_OPT = typer.Option(None, "--profiles-dir", parser=PATH, help="Profile folder (default: $ROBOTASK_PROFILES, else your data directory).")


def _store(profiles_dir: Path | None):
    from robotask.profiles.store import ProfileStore

    return ProfileStore(profiles_dir)


@profile_app.command("show")
@guarded
def show(user: str = typer.Option(..., "--user", "-u", help="Whose profile."), world: str = World, profiles_dir: Path = PROFILES_OPT) -> None:
    """A table per attribute class: value, count, probability with a bar, and the class's threshold."""
    check_world(world)
    store = _store(profiles_dir)
    path = store.path(user)
    profile = store.load(user, world)
    if not path.exists():
        known = store.users()
        raise CommandError(f"{user} has no profile in {store.dir}; "
                           + (f"known users: {', '.join(known)}" if known else "no user has one yet"))
    console = Console()
    console.print(f"[bold]{user}[/], {world}-attribute world  [dim]{path}[/]")
    for cls in profile.voc.classes:
        probs = profile.probabilities(cls.name)
        table = Table(title=f"{cls.name} (N = {profile.total(cls.name)}, threshold {profile.threshold(cls.name):.2f})", title_justify="left")
        table.add_column("value")
        table.add_column("count", justify="right")
        table.add_column("P", justify="right")
        table.add_column("")
        for value in cls.values:
            p = probs[value]
            table.add_row(value, str(profile.counts[cls.name][value]), f"{p:.2f}", "█" * round(p * 20))
        console.print(table)


@profile_app.command("list")
@guarded
def list_(profiles_dir: Path = PROFILES_OPT) -> None:
    """The users that have a profile."""
    store = _store(profiles_dir)
    users = store.users()
    if not users:
        typer.echo(f"no profiles in {store.dir}")
        return
    for name in users:
        typer.echo(name)


@profile_app.command("reset")
@guarded
def reset(
    user: str = typer.Option(..., "--user", "-u", help="Whose profile."),
    yes: bool = typer.Option(False, "--yes", "-y", help="Do not ask for confirmation."),
    profiles_dir: Path = PROFILES_OPT,
) -> None:
    """Delete a user's profile (asks first unless --yes)."""
    store = _store(profiles_dir)
    path = store.path(user)
    if not path.exists():
        typer.echo(f"{user} has no profile")
        return
    if not yes and not typer.confirm(f"Delete the profile of {user} ({path})?", default=False):
        typer.echo("kept")
        return
    store.reset(user)
    typer.echo(f"deleted the profile of {user}")
