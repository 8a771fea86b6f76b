"""Scenes as text that everyone can read: a glyph for the type, a letter for the colour (as well as its hue), a
letter for the material, the agent in a colour no object has, numbered rows and columns, and a legend in words.

``plain`` gives the same information in ASCII without colour (fonts without the glyphs, screen readers, logs).
Every glyph used here is in DejaVu Sans Mono, a common terminal font.
"""

from __future__ import annotations

from collections.abc import Sequence

from rich.console import Console, Group
from rich.style import Style
from rich.text import Text

from robotask.core.attributes import ObjectDesc

GLYPHS = {"ball": "●", "box": "■", "key": "⊸"}
PLAIN_GLYPHS = {"ball": "O", "box": "X", "key": "K"}
COLOUR_LETTERS = {"red": "R", "green": "G", "blue": "B", "purple": "P", "yellow": "Y", "grey": "E"}
MATERIAL_LETTERS = {"metal": "m", "plastic": "p"}
ARROWS = ("▶", "▼", "◀", "▲")  # minigrid directions: right, down, left, up
PLAIN_ARROWS = (">", "v", "<", "^")
HEADINGS = ("right", "down", "left", "up")
MOVES = {"forward": "↑", "left": "↺", "right": "↻", "pickup": "⊕", "drop": "⊖"}
PLAIN_MOVES = {"forward": "^", "left": "<", "right": ">", "pickup": "+", "drop": "-"}
"""ASCII move signs that no colour, type or material letter shares."""
MOVE_WORDS = {"forward": "forward", "left": "turn left", "right": "turn right", "pickup": "pick up", "drop": "drop"}
WALL_STYLE = Style(color="rgb(100,100,100)")
AGENT_STYLE = Style(color="black", bgcolor="white", bold=True)
"""A black arrow on a white patch (no object is white): visible on a dark and on a light terminal alike."""
MIN_CONTRAST = 4.5
"""WCAG's contrast ratio for normal text, which every colour letter meets against its own background."""


def _luminance(rgb: tuple[int, int, int]) -> float:
    def linear(c: float) -> float:
        c /= 255
        return c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (linear(v) for v in rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast(a: tuple[int, int, int], b: tuple[int, int, int]) -> float:
    """The WCAG contrast ratio of two colours (1 to 21)."""
    la, lb = sorted((_luminance(a), _luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def letter_colours(desc: ObjectDesc) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """(foreground, background) of an object's letters: the object's own shade as the background, and black or
    white on it, whichever contrasts more, so that the letters read on any terminal background."""
    from robotask.core.world import shade

    back = shade(desc.colour, desc.material)
    fore = max(((0, 0, 0), (255, 255, 255)), key=lambda f: contrast(f, back))
    return fore, back


def object_style(desc: ObjectDesc) -> Style:
    """The style of an object's glyph: its own colour (the hue, as well as the letter)."""
    r, g, b = letter_colours(desc)[1]
    return Style(color=f"rgb({r},{g},{b})", bold=True, underline=desc.material == "metal")


def letter_style(desc: ObjectDesc) -> Style:
    """The style of an object's colour and material letters (see :func:`letter_colours`)."""
    (fr, fg, fb), (br, bg, bb) = letter_colours(desc)
    return Style(color=f"rgb({fr},{fg},{fb})", bgcolor=f"rgb({br},{bg},{bb})", bold=True)


def cell_code(desc: ObjectDesc, plain: bool = False) -> str:
    """The characters of one object's cell: type glyph, colour letter, material letter (when it has one)."""
    glyph = (PLAIN_GLYPHS if plain else GLYPHS)[desc.type]
    return glyph + COLOUR_LETTERS[desc.colour] + (MATERIAL_LETTERS[desc.material] if desc.material else "")


def _append_code(text: Text, desc: ObjectDesc, plain: bool, width: int | None = None) -> None:
    """An object's glyph in its colour, then its letters on a patch of that colour (padded to ``width``)."""
    code = cell_code(desc, plain)
    if plain:
        text.append(code if width is None else f"{code:<{width}}")
        return
    text.append(code[0], object_style(desc))
    text.append(code[1:], letter_style(desc))
    if width is not None:
        text.append(" " * (width - len(code)))


def moves_line(plain: bool = False) -> str:
    """The legend of the moves line."""
    table = PLAIN_MOVES if plain else MOVES
    return "moves: " + ", ".join(f"{table[m]} {MOVE_WORDS[m]}" for m in MOVES)


def render_scene(
    objects: Sequence[tuple[ObjectDesc, tuple[int, int]]],
    agent_pos: tuple[int, int],
    agent_dir: int,
    *,
    size: int,
    carrying: ObjectDesc | None = None,
    title: str | None = None,
    plain: bool = False,
) -> Group:
    """A grid (numbered rows and columns) followed by a legend of the letters and every object in words."""
    at = {tuple(pos): desc for desc, pos in objects}
    width = 4 if any(d.material for d in at.values()) else 3  # characters per cell: the code and a space
    style = (lambda s: Style()) if plain else (lambda s: s)
    grid = Text()
    # the walls left and right are one character wide, so that an 18x18 room of the three-attribute world fits
    # 80 columns (3 + 1 + 18 * 4 + 1)
    cells = lambda x: 1 if x in (0, size - 1) else width  # noqa: E731
    grid.append(
        "   " + "".join(f"{x:<{width}}" if 0 < x < size - 1 else " " * cells(x) for x in range(size)) + "\n",
        style(Style(dim=True)),
    )
    for y in range(size):
        grid.append(f"{y:>2} " if 0 < y < size - 1 else "   ", style(Style(dim=True)))
        for x in range(size):
            if x in (0, size - 1) or y in (0, size - 1):
                grid.append(("#" if plain else "█") * cells(x), style(WALL_STYLE))
            elif (x, y) == tuple(agent_pos):
                arrow = (PLAIN_ARROWS if plain else ARROWS)[agent_dir]
                grid.append(f"{arrow:<{width}}", style(AGENT_STYLE))
            elif (x, y) in at:
                _append_code(grid, at[(x, y)], plain, width)
            else:
                grid.append(f"{'.' if plain else '·':<{width}}", style(Style(color="grey35")))
        grid.append("\n")
    legend = Text()
    arrow = (PLAIN_ARROWS if plain else ARROWS)[agent_dir]
    legend.append(f"agent {arrow} at column {agent_pos[0]}, row {agent_pos[1]}, facing {HEADINGS[agent_dir]}")
    if carrying is not None:
        legend.append(f", carrying the {carrying.words()}")
    legend.append("\n")
    descs = list(at.values()) + ([carrying] if carrying else [])
    glyphs = PLAIN_GLYPHS if plain else GLYPHS
    keys = [f"{glyphs[t]} {t}" for t in GLYPHS if any(d.type == t for d in descs)]
    keys += [f"{COLOUR_LETTERS[c]} {c}" for c in COLOUR_LETTERS if any(d.colour == c for d in descs)]
    keys += [f"{MATERIAL_LETTERS[m]} {m}" for m in MATERIAL_LETTERS if any(d.material == m for d in descs)]
    legend.append("key: " + ", ".join(keys) + "\n", style(Style(dim=True)))
    for desc, pos in sorted(objects, key=lambda o: (o[1][1], o[1][0])):
        _append_code(legend, desc, plain)
        legend.append(f"  {desc.words()} at column {pos[0]}, row {pos[1]}\n")
    parts = ([Text(title, style=style(Style(bold=True)))] if title else []) + [grid, legend]
    return Group(*parts)


def make_console(plain: bool = False, **kwargs) -> Console:
    """The console of a command; ``plain``: no colour and no terminal effects."""
    if plain:
        return Console(color_system=None, highlight=False, emoji=False, **kwargs)
    return Console(**kwargs)
