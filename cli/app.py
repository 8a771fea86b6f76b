"""The `robotask` command: the root Typer app and its sub-commands."""

from __future__ import annotations

import typer

from robotask.cli.options import Command

from robotask import __version__
from robotask.cli.scene import scene
from robotask.cli.train import train_app
from robotask.cli.translate import translate
from robotask.cli.say import chat, say
from robotask.cli.profile import profile_app
from robotask.cli.eval import eval_
from robotask.cli.babyai import babyai

app = typer.Typer(
    rich_markup_mode=None,
    name="robotask",
    help="Tell a simulated robot what to fetch. robotask translates your words into Boolean expressions over "
    "learned value functions, asks when the words fit more than one object, learns your preferences, and acts."
    "\n\n\b\nExamples:\n  robotask scene --seed 7\n  robotask say \"pick up the ball\" --user alice\n"
    "  robotask chat --user alice\n  robotask profile show --user alice\n  robotask eval --suite thesis --out eval-report\n  robotask babyai GoToLocal PickupLoc --episodes 100",
    invoke_without_command=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"robotask {__version__}")
        raise typer.Exit()


@app.callback()
def root(
    ctx: typer.Context,
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version and exit."),
) -> None:
    """robotask: compositional value functions, a T5 translator, clarifying questions and preference profiles.

    \b
    Examples:
      robotask scene --seed 7
      robotask say "pick up the ball" --user alice
      robotask chat --user alice
      robotask profile show --user alice
      robotask eval --suite thesis --out eval-report
    """
    if ctx.invoked_subcommand is None:  # `robotask` alone: the help, and no error
        typer.echo(ctx.get_help())
        raise typer.Exit(0)


# short help: one whole sentence each for the command list (the docstrings' first sentences are longer)
app.command(cls=Command, short_help="Draw a scene of a pickup world as text.")(scene)
app.command(cls=Command, short_help="Show how an instruction is read.")(translate)
app.command(cls=Command, short_help="Tell the robot what to fetch, once.")(say)
app.command(cls=Command, short_help="Talk with the robot: several instructions in a row.")(chat)
app.command("eval", cls=Command, short_help="Run the thesis' experiments and more.")(eval_)
app.command(cls=Command, short_help="Play BabyAI's own single-room levels.")(babyai)
app.add_typer(train_app, name="train")
app.add_typer(profile_app, name="profile")


def main() -> None:
    """Console-script entry point."""
    import sys

    # Text that is not valid UTF-8 is kept as lone surrogates on the way in (and reported as invalid text);
    # on the way out it is escaped rather than raising in the middle of an interaction.
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    if sys.stdin is not None and hasattr(sys.stdin, "reconfigure"):
        sys.stdin.reconfigure(errors="surrogateescape")
    app()
