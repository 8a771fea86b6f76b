"""`robotask translate`: words to a Boolean task expression."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from robotask.cli.errors import CommandError, guarded
from robotask.cli.models import load_translator
from robotask.cli.options import (
    BACKEND_OPT,
    BackendName,
    World,
    WorldName,
    check_world,
    path_option,
)
from robotask.cli.text import visible

if TYPE_CHECKING:
    from robotask.core.language.model import Translation


def read_stdin_lines() -> list[str]:
    """Every line of stdin, decoded as UTF-8 with invalid bytes kept as lone surrogates, so that a bad line is
    reported on its own (``invalid_text``) and the others are still translated."""
    if sys.stdin is None or sys.stdin.closed:
        raise CommandError("stdin is closed: pipe lines into `robotask translate -`, or give the text as an argument")
    try:
        data = sys.stdin.buffer.read()
    except (OSError, ValueError) as exc:
        raise CommandError(f"cannot read stdin: {exc}") from None
    text = data.decode("utf-8", "surrogateescape")
    # lines end at "\n" (or "\r\n") only: str.splitlines would also split at a lone CR, a form feed, U+2028 ...,
    # and a batch's outputs would no longer line up with its inputs
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    return [line.removesuffix("\r") for line in lines]


def _line(tr: Translation, as_json: bool) -> str:
    if as_json:
        return json.dumps(tr.as_json())
    if not tr.ok:
        return f"Error: {visible(tr.error)}"
    expr = "ANY" if tr.no_preference else visible(tr.expression)
    if tr.confirm:  # the readings differ and the T5 stands against the reader's, or words were left out: asked first
        left_out = ", ".join(f"'{visible(w)}'" for w in tr.unknown_words)
        expr += f"  (read back before acting; left out: {left_out})" if left_out else "  (read back before acting)"
    if tr.task is None:
        return expr
    place = f" ({tr.task.place.value})" if tr.task.place is not None else ""
    anchor_place = f" ({tr.anchor_place.value})" if tr.anchor_place is not None else ""
    anchor = f" next to: {visible(tr.anchor)}{anchor_place}" if tr.anchor is not None else ""
    verb = tr.task.verb.value.removesuffix(" next to")
    return f"{verb}{place}" if tr.expression is None and not tr.no_preference else f"{verb}{place}: {expr}{anchor}"


@guarded
def translate(
    text: str = typer.Argument(
        ..., metavar="TEXT", help="What you would say to the robot, or '-' to translate every line of stdin."
    ),
    world: WorldName = World,
    as_json: bool = typer.Option(
        False,
        "--json",
        help="Print one JSON object per line: text, expression, tokens, confidence, and error and error_kind when "
        "rejected.",
    ),
    models: Path = path_option("--models", "DIR", "Folder holding translator-<world> (default: shipped models)."),
    checkpoint: Path = path_option("--checkpoint", "DIR", "A local pretrained T5 checkpoint folder to use instead."),
    backend: BackendName = BACKEND_OPT,  # noqa: ARG001 (applied by its callback)
) -> None:
    """Translate an instruction into the canonical Boolean expression over base tasks.

    \b
    Examples:
      robotask translate "pick up the red ball"
      robotask translate "the green box or the red ball" --json
      printf 'the red key\\nthe ball\\n' | robotask translate -

    Prints the expression and exits 0, or the reason it was rejected and exits 1 (unknown words are named).
    'ANY' means no preference ("either"). With '-', every stdin line gets one output line, in order, exit 0."""
    world = check_world(world)
    translator = load_translator(world, models, checkpoint)
    if text == "-":
        lines = read_stdin_lines()
        results = translator.translate_many(lines) if lines else []
        for tr in results:
            typer.echo(_line(tr, as_json))
        return
    tr = translator.translate(text)
    typer.echo(_line(tr, as_json), err=not tr.ok and not as_json)
    if not tr.ok:
        raise typer.Exit(1)
