"""Scenes as text that everyone can read: a glyph for the type, a letter for the colour (as well as its hue), a
letter for the material, the agent in a colour no object has, numbered rows and columns, and a legend in words.

``plain`` gives the same information in ASCII without colour (fonts without the glyphs, screen readers, logs).
Every glyph used here is in DejaVu Sans Mono, a common terminal font.
"""

from __future__ import annotations

from collections.abc import Sequence

from rich.console import Group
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
PLAIN_MOVES = {"forward": "F", "left": "L", "right": "R", "pickup": "P", "drop": "D"}
MOVE_WORDS = {"forward": "forward", "left": "turn left", "right": "turn right", "pickup": "pick up", "drop": "drop"}
WALL_STYLE = Style(color="rgb(100,100,100)")
AGENT_STYLE = Style(color="white", bold=True, reverse=True)  # no object is white


def object_style(desc: ObjectDesc) -> Style:
    from robotask.core.world import shade

    r, g, b = shade(desc.colour, desc.material)
    if desc.material == "metal":  # a darker shade, so make it legible on a dark background
        return Style(color=f"rgb({r},{g},{b})", bold=True, underline=True)
    return Style(color=f"rgb({r},{g},{b})", bold=True)


def cell_code(desc: ObjectDesc, plain: bool = False) -> str:
    """The characters of one object's cell: type glyph, colour letter, material letter (when it has one)."""
    glyph = (PLAIN_GLYPHS if plain else GLYPHS)[desc.type]
    return glyph + COLOUR_LETTERS[desc.colour] + (MATERIAL_LETTERS[desc.material] if desc.material else "")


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
    grid.append("   " + "".join(f"{x:<{width}}" if 0 < x < size - 1 else " " * width for x in range(size)) + "\n",
                style(Style(dim=True)))
    for y in range(size):
        grid.append(f"{y:>2} " if 0 < y < size - 1 else "   ", style(Style(dim=True)))
        for x in range(size):
            if x in (0, size - 1) or y in (0, size - 1):
                grid.append(("#" if plain else "█") * width, style(WALL_STYLE))
            elif (x, y) == tuple(agent_pos):
                arrow = (PLAIN_ARROWS if plain else ARROWS)[agent_dir]
                grid.append(f"{arrow:<{width}}", style(AGENT_STYLE))
            elif (x, y) in at:
                desc = at[(x, y)]
                grid.append(f"{cell_code(desc, plain):<{width}}", style(object_style(desc)))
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
        legend.append(cell_code(desc, plain), style(object_style(desc)))
        legend.append(f"  {desc.words()} at column {pos[0]}, row {pos[1]}\n")
    parts = ([Text(title, style=style(Style(bold=True)))] if title else []) + [grid, legend]
    return Group(*parts)
