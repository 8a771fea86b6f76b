"""Option values coerced without pydantic where they are plainly valid.

Typer coerces every option it parses through a pydantic ``TypeAdapter``: a start that parses one option imports
pydantic and builds an adapter per option, about a tenth of a second that every command paid before answering.
The options robotask declares are flags, strings, whole or real numbers in a range, choices and values read by a parser
of robotask's own; those are coerced here when the value is plainly valid. Anything else, and every value that is
not valid (so every error message), goes the way Typer's own coercion goes. Installed once, by the app; where the
installed Typer lacks what this relies on, nothing is installed and Typer coerces everything as before.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from enum import Enum
from typing import Any, get_args, get_origin

try:  # Typer's internals, loaded with typer itself; without them nothing is installed
    from typer._coercion import build_runtime_param
    from typer._param_types import coerce_cli_choice
    from typer.core import _TyperParameter
except ImportError:  # pragma: no cover (another Typer)
    _TyperParameter = None

_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
"""What pydantic reads as a whole or a real number, and Python the same way (other forms go to Typer)."""


class _Unsure(Exception):
    """The value is not plainly valid: let Typer coerce it (and word the error)."""


def _leaf(annotation: Any, info: Any) -> Callable[[Any, Any], Any] | None:
    """A coercion of one value (value, ctx) -> result for the kinds handled here; None for any other kind."""
    if getattr(info, "parser", None) is not None:
        parser = info.parser

        def parse(value: Any, ctx: Any) -> Any:
            try:
                return parser(value)
            except Exception:  # Typer's coercion calls it again and words the error
                raise _Unsure from None

        return parse
    if isinstance(annotation, type) and issubclass(annotation, Enum):
        choices = list(annotation)

        def choose(value: Any, ctx: Any) -> Any:
            try:
                return coerce_cli_choice(value, choices=choices, case_sensitive=info.case_sensitive, ctx=ctx)
            except ValueError:
                raise _Unsure from None

        return choose
    if annotation in (bool, str):  # a flag that already reads True or False, or a string as typed

        def exact(value: Any, ctx: Any) -> Any:
            if not isinstance(value, annotation):
                raise _Unsure
            return value

        return exact
    if annotation in (int, float) and not getattr(info, "clamp", False):
        lo, hi = info.min, info.max
        pattern = _INT if annotation is int else _FLOAT

        def number(value: Any, ctx: Any) -> Any:
            if isinstance(value, str) and pattern.fullmatch(value):
                out = annotation(value)
            elif type(value) is annotation:
                out = value
            else:
                raise _Unsure
            if (lo is not None and out < lo) or (hi is not None and out > hi) or out != out:  # NaN is not plain
                raise _Unsure
            return out

        return number
    return None


class _FastParam:
    """A Typer runtime parameter for one option of a kind :func:`_leaf` handles."""

    def __init__(self, descriptor: Any, leaf: Callable[[Any, Any], Any], many: bool) -> None:
        self.descriptor, self.leaf, self.many = descriptor, leaf, many

    def coerce(self, value: Any, param: Any, ctx: Any) -> Any:
        multi = param.multiple or param.nargs == -1
        try:
            if value is None:
                return () if multi else None
            if self.many:
                if isinstance(value, str) or not isinstance(value, (list, tuple)):
                    raise _Unsure
                return [self.leaf(v, ctx) for v in value]
            if multi:
                raise _Unsure
            return self.leaf(value, ctx)
        except _Unsure:
            return self._typers(param).coerce(value, param=param, ctx=ctx)

    def _typers(self, param: Any) -> Any:
        slow = build_runtime_param(self.descriptor)
        param._runtime_param = slow
        return slow


def fast_param(descriptor: Any) -> _FastParam | None:
    """The fast coercion of an option's type descriptor, or None where Typer's own is needed."""
    if getattr(descriptor, "file_annotation", None) is not None:
        return None
    annotation, info = descriptor.annotation, descriptor.parameter_info
    many = get_origin(annotation) is list
    if many:
        args = get_args(annotation)
        if len(args) != 1:
            return None
        annotation = args[0]
    leaf = _leaf(annotation, info)
    return None if leaf is None else _FastParam(descriptor, leaf, many)


def install() -> bool:
    """Coerce plainly valid values of the kinds above without pydantic (True when installed)."""
    if _TyperParameter is None:
        return False
    original = getattr(_TyperParameter, "get_runtime_param", None)
    if original is None or getattr(original, "robotask_fast", False):
        return original is not None

    def get_runtime_param(self: Any) -> Any:
        if getattr(self, "_runtime_param", None) is None and hasattr(self, "type_descriptor"):
            self._runtime_param = fast_param(self.type_descriptor)
        return original(self)

    get_runtime_param.robotask_fast = True  # type: ignore[attr-defined]
    _TyperParameter.get_runtime_param = get_runtime_param  # type: ignore[method-assign]
    return True


__all__ = ["fast_param", "install"]
