"""Typer options generated from a settings dataclass: one source for names, defaults, limits and help."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import re
import textwrap
import typing
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

import typer

from robotask.cli.options import FRACTION, PATH
from robotask.core.ranges import Range


@cache
def field_docs(cls: type) -> dict[str, str]:
    """The docstring written under each field of dataclass ``cls`` (as its source has them), on one line."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs = {}
    for node, after in zip(body, body[1:]):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def config_parameters(
    cls: type,
    *,
    skip: set[str] = frozenset(),
    rename: dict[str, str] | None = None,
    limits: Mapping[str, Range] | None = None,
    choices: dict[str, type] | None = None,
    prefix: str = "",
) -> list[inspect.Parameter]:
    """Keyword parameters, one Typer option per field of ``cls`` not in ``skip``: ``--field-name`` (or
    ``rename``), the field's default, its docstring as help, ``limits`` (the config's ranges) as Typer checks,
    ``choices``
    (an Enum per field) for fields with a fixed set of values. Booleans get ``--x/--no-x``; a field whose
    default is None takes a path. Parameter names are ``prefix + field``."""
    hints = typing.get_type_hints(cls)
    docs, rename, limits, choices = field_docs(cls), rename or {}, limits or {}, choices or {}
    flags = {f.name: "--" + rename.get(f.name, f.name.replace("_", "-")) for f in dataclasses.fields(cls)}
    out = []
    for f in dataclasses.fields(cls):
        if f.name in skip or f.default is dataclasses.MISSING:
            continue
        flag = flags[f.name]
        help_ = _for_people(docs.get(f.name, ""), {k: v for k, v in flags.items() if k not in skip}, skip)
        hint, default = hints[f.name], f.default
        allowed = limits.get(f.name, Range())
        lo, hi = allowed.lo, allowed.hi
        if f.name in choices:
            annotation, option = choices[f.name], typer.Option(choices[f.name](default), flag, help=help_)
        elif hint is bool:
            name = flag[2:]
            annotation, option = bool, typer.Option(default, f"{flag}/--no-{name}", help=help_)
        elif hint is int or hint == int | None:
            annotation = int
            option = typer.Option(default, flag, metavar="N", min=lo, max=hi, help=help_)
        elif hint is float:
            if (lo, hi) == (0, 1):
                annotation, option = float, typer.Option(default, flag, metavar="SHARE", parser=FRACTION, help=help_)
            else:
                annotation = float
                option = typer.Option(default, flag, metavar="X", min=lo, max=hi, help=help_)
        elif hint == str | None:
            annotation, option = Path, typer.Option(None, flag, metavar="DIR", parser=PATH, help=help_)
        else:
            raise TypeError(f"no option for field {f.name} of type {hint}")
        out.append(
            inspect.Parameter(prefix + f.name, inspect.Parameter.KEYWORD_ONLY, default=option, annotation=annotation)
        )
    return out


_ROLE = re.compile(r":(?:data|class|func|meth|attr|mod):`~?([^`]+)`")


def _for_people(text: str, flags: dict[str, str], skip: set[str]) -> str:
    """A field's docstring as help: documentation roles as plain words, other fields named by their options (a
    field without an option by its words)."""
    text = _ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1], text)
    for name, flag in flags.items():
        text = re.sub(rf"\b{name}\b", flag, text)
    for name in skip:
        text = re.sub(rf"\b{name}\b", name.replace("_", " "), text)
    return text


def with_parameters(func: Any, parameters: list[inspect.Parameter]) -> Any:
    """``func`` (taking ``**kwargs`` after its own parameters) shown to Typer with ``parameters`` added."""
    own = [p for p in inspect.signature(func).parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    own = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own]
    func.__signature__ = inspect.Signature(own + parameters)
    return func
