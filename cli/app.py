"""The `robotask` command: the root Typer app and its sub-commands."""

from __future__ import annotations

import importlib
import re
import sys
from difflib import get_close_matches
from typing import Any

import typer
from typer.core import TyperGroup

from robotask.cli import coercion
from robotask.core.version import VERSION as __version__

coercion.install()

COMMANDS: dict[str, tuple[str, str, str]] = {
    "scene": ("robotask.cli.scene", "scene", "Draw a scene of a pickup world as text."),
    "translate": ("robotask.cli.translate", "translate", "Show how an instruction is read."),
    "say": ("robotask.cli.say", "say", "Tell the robot what to fetch, once."),
    "chat": ("robotask.cli.chat", "chat", "Talk with the robot: several instructions in a row."),
    "eval": ("robotask.cli.eval", "eval_", "Run the thesis' experiments and more."),
    "babyai": ("robotask.cli.babyai", "babyai", "Play BabyAI's own single-room levels."),
    "train": ("robotask.cli.train", "train_app", "Train the value functions or the translator of a world."),
    "profile": ("robotask.cli.profile", "profile_app", "Show, list, set or reset users' preference profiles."),
}
"""Every sub-command: its module, the function (or Typer group) in it, and its line in the command list (one
whole sentence). A command's module is imported only when that command runs or shows its help."""


_VALIDATOR_WORDS = (
    (re.compile(r"^Value error, "), ""),
    (re.compile(r"Input should be less than or equal to (\S+)"), r"it must be at most \1"),
    (re.compile(r"Input should be greater than or equal to (\S+)"), r"it must be at least \1"),
    (re.compile(r"Input should be less than (\S+)"), r"it must be less than \1"),
    (re.compile(r"Input should be greater than (\S+)"), r"it must be more than \1"),
    (re.compile(r"Input should be a valid integer.*"), "it is not a whole number"),
    (re.compile(r"Input should be a valid number.*"), "it is not a number"),
)


def plain_words(message: str) -> str:
    """A message of the option validator in robotask's words ("Input should be less than or equal to 18": "it
    must be at most 18").

    >>> plain_words("Value error, 'four' is not one of 'two', 'three'.")
    "'four' is not one of 'two', 'three'."
    >>> plain_words("Input should be less than or equal to 18")
    'it must be at most 18'
    """
    for pattern, words in _VALIDATOR_WORDS:
        message = pattern.sub(words, message)
    return message


class LazyCommands(TyperGroup):
    """The root command, whose sub-commands load on first use: `robotask --help` lists them from
    :data:`COMMANDS`, and `robotask translate ...` imports the translate command alone."""

    def list_commands(self, ctx: typer.Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: typer.Context, cmd_name: str) -> Any:
        if cmd_name not in COMMANDS:
            return None
        if cmd_name not in self.commands:
            module, attribute, short_help = COMMANDS[cmd_name]
            target = getattr(importlib.import_module(module), attribute)
            if isinstance(target, typer.Typer):
                command = typer.main.get_command(target)
            else:
                from robotask.cli.options import Command  # rich and the rules: off `robotask --help`

                single = typer.Typer(rich_markup_mode=None, add_completion=False)
                single.command(cmd_name, cls=Command, short_help=short_help)(target)
                command = typer.main.get_command(single)
            command.name = cmd_name
            self.commands[cmd_name] = command
        return self.commands[cmd_name]

    def format_commands(self, ctx: typer.Context, formatter: Any) -> None:
        rows = [(name, short_help) for name, (_, _, short_help) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def invoke(self, ctx: typer.Context) -> Any:
        try:
            return super().invoke(ctx)
        except typer.BadParameter as exc:  # a bad option value: said in robotask's words, not the validator's
            exc.message = plain_words(exc.message)
            raise

    def resolve_command(self, ctx: typer.Context, args: list[str]) -> Any:
        if args and args[0] not in COMMANDS and not args[0].startswith("-"):
            matches = get_close_matches(args[0], list(COMMANDS))
            hint = f" Did you mean {', '.join(repr(m) for m in matches)}?" if matches else ""
            ctx.fail(f"No such command {args[0]!r}.{hint}")
        return super().resolve_command(ctx, args)


app = typer.Typer(
    cls=LazyCommands,
    rich_markup_mode=None,
    name="robotask",
    help="Tell a simulated robot what to fetch. robotask translates your words into Boolean expressions over "
    "learned value functions, asks when the words fit more than one object, learns your preferences, and acts."
    '\n\n\b\nExamples:\n  robotask scene --seed 7\n  robotask say "pick up the ball" --user alice\n'
    "  robotask chat --user alice\n  robotask profile show --user alice\n  robotask eval --suite thesis --out "
    "eval-report\n  robotask babyai GoToLocal PickupLoc --episodes 100",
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
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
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


def main() -> None:
    """Console-script entry point."""
    # Text that is not valid UTF-8 is kept as lone surrogates on the way in (and reported as invalid text);
    # on the way out it is escaped rather than raising in the middle of an interaction.
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    if sys.stdin is not None and hasattr(sys.stdin, "reconfigure"):
        sys.stdin.reconfigure(errors="surrogateescape")
    app()
