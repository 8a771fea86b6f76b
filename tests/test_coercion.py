"""Option values coerced without pydantic give what Typer's own coercion gives, for every option of every command."""

from __future__ import annotations

import pytest
import typer
from typer._coercion import build_runtime_param
from typer.main import get_command

from robotask.cli.app import app
from robotask.cli.coercion import fast_param

SAMPLES = ["0", "5", "-3", "+7", "18", "0.5", "1e3", " 5", "5.0", "inf", "nan", "two", "three", "numpy", "torch"]


def _options():
    root = get_command(app)
    ctx = typer.Context(root)
    for name in root.list_commands(ctx):
        command = root.get_command(ctx, name)
        groups = (
            [command]
            if not hasattr(command, "list_commands")
            else [command.get_command(ctx, n) for n in command.list_commands(ctx)]
        )
        for cmd in groups:
            for param in cmd.params:
                if hasattr(param, "type_descriptor"):
                    yield f"{name} {cmd.name} {param.name}", cmd, param


def _coerce(runtime, value, param, cmd):
    try:
        return ("ok", repr(runtime.coerce(value, param=param, ctx=typer.Context(cmd))))  # repr: NaN is NaN
    except Exception as exc:  # noqa: BLE001 - the kind and the words are what is compared
        return ("error", type(exc).__name__, str(exc))


@pytest.mark.parametrize("where, cmd, param", list(_options()), ids=lambda x: x if isinstance(x, str) else "")
def test_fast_coercion_gives_typers_result(where, cmd, param):
    fast = fast_param(param.type_descriptor)
    assert fast is not None, where  # every option robotask declares is of a kind coerced without pydantic
    slow = build_runtime_param(param.type_descriptor)
    values = [param.default, *SAMPLES] if not (param.multiple or param.nargs == -1) else [(), ["red"], ["a", "b"]]
    for value in values:
        assert _coerce(fast, value, param, cmd) == _coerce(slow, value, param, cmd), (where, value)
