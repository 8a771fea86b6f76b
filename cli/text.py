"""Text that came from a person, a file or a model is data: shown as it is, never as markup or terminal control.

:func:`visible` replaces every control character (C0, DEL, C1, the Unicode line and paragraph separators and the
bidirectional overrides) by its escape, so ``\\x1b[2J`` prints as those characters instead of clearing the screen;
:func:`shown` also escapes rich markup, for text placed inside a markup string. Every place that prints such text
uses one of the two.
"""

from __future__ import annotations

import re

from rich.markup import escape

_CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\u200e\u200f\u202a-\u202e\u2066-\u2069\ufeff]")
_CONTROL_OR_NEWLINE = re.compile(_CONTROL.pattern[:-1] + r"\n]")


_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(match: re.Match[str]) -> str:
    char = match.group()
    if char in _NAMED:
        return _NAMED[char]
    code = ord(char)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def visible(text: object, *, lines: bool = False) -> str:
    """``text`` with its control characters written as escapes (``\\n`` kept only where ``lines`` is true).

    >>> visible("re\\x1b[2Jd")
    're\\\\x1b[2Jd'
    >>> visible("two\\nlines")
    'two\\\\nlines'
    """
    return (_CONTROL if lines else _CONTROL_OR_NEWLINE).sub(_escape, str(text))


MAX_MESSAGE = 300
"""The longest error line, ``Error: `` included."""
LONG_WORD = 100
"""A word (a path, a value) longer than this is shortened in the middle."""


def one_line(text: object, limit: int = MAX_MESSAGE - len("Error: ")) -> str:
    """``text`` as one line of at most ``limit`` characters: line breaks and runs of spaces become one space, and a
    long path or value is shortened in the middle ("/tmp/aaa...aaa/x.json") before the message itself is.

    >>> one_line("first line\\nsecond line")
    'first line second line'
    >>> len(one_line("cannot read " + "/very" * 200 + "/x.json: no such file")) <= 293
    True
    """
    line = " ".join(str(text).split())
    if len(line) <= limit:
        return line
    words = [
        w if len(w) <= LONG_WORD else w[: LONG_WORD // 2 - 2] + "..." + w[2 - LONG_WORD // 2 :] for w in line.split()
    ]
    line = " ".join(words)
    if len(line) > limit:  # the start names what is wrong, the end says what to do: the middle goes
        head = (limit - 3) * 3 // 5
        line = line[:head] + "..." + line[len(line) - (limit - 3 - head) :]
    return line


ECHO_CHARS = 200
"""How much of a person's line is echoed back (a line past the length limit is refused, not repeated whole)."""


def echoed(text: str) -> str:
    """:func:`shown` of at most :data:`ECHO_CHARS` characters of a line a person typed.

    >>> echoed("x" * 300).endswith("…")
    True
    """
    return shown(text[:ECHO_CHARS]) + ("…" if len(text) > ECHO_CHARS else "")


def shown(text: object, *, lines: bool = False) -> str:
    """:func:`visible`, then escaped for rich markup: safe inside ``console.print(f"[bold]...[/] {shown(x)}")``.

    >>> shown("pick up the [/] ball")
    'pick up the \\\\[/] ball'
    """
    return escape(visible(text, lines=lines))
