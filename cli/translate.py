"""`robotask translate`: words to a Boolean task expression."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer

from robotask.cli.errors import CommandError, guarded
from robotask.cli.options import World, check_world


def _line(tr, as_json: bool) -> str:
    if as_json:
        return json.dumps(tr.as_json())
    if not tr.ok:
        return f"error: {tr.error}"
    return "ANY" if tr.no_preference else str(tr.expression)


@guarded
def translate(
    text: str = typer.Argument(..., help="What you would say to the robot, or '-' to translate every line of stdin."),
    world: str = World,
    as_json: bool = typer.Option(False, "--json", help="Print {text, expression, tokens, confidence[, error]}."),
    models: Path = typer.Option(None, "--models", help="Folder holding translator-<world> (default: shipped models)."),
    checkpoint: Path = typer.Option(None, "--checkpoint", help="A local pretrained T5 checkpoint folder to use instead."),
) -> None:
    """Translate an instruction into the canonical Boolean expression over base tasks.

    Prints the expression and exits 0, or the reason it was rejected and exits 1 (unknown words are named).
    'ANY' means no preference ("either"). With '-', every stdin line gets one output line, in order, exit 0."""
    check_world(world)
    from robotask.cli.models import load_translator

    translator = load_translator(world, models, checkpoint)
    if text == "-":
        try:
            lines = sys.stdin.read().splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise CommandError(f"cannot read stdin: {exc}") from None
        results = translator.translate_many(lines) if lines else []
        for tr in results:
            typer.echo(_line(tr, as_json))
        return
    tr = translator.translate(text)
    typer.echo(_line(tr, as_json), err=not tr.ok and not as_json)
    if not tr.ok:
        raise typer.Exit(1)
