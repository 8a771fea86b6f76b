"""Scenes as rich text: object glyphs in their colours (metal darker), the agent as an arrow, a legend in words."""

from __future__ import annotations

from collections.abc import Sequence

from rich.console import Group
from rich.style import Style
from rich.text import Text

from robotask.core.attributes import ObjectDesc

GLYPHS = {"ball": "●", "box": "■", "key": "⚷"}
ARROWS = ("▶", "▼", "◀", "▲")  # minigrid directions: right, down, left, up
HEADINGS = ("right", "down", "left", "up")
WALL_STYLE = Style(color="rgb(100,100,100)")


def object_style(desc: ObjectDesc) -> Style:
    from robotask.core.world import shade

    r, g, b = shade(desc.colour, desc.material)
    return Style(color=f"rgb({r},{g},{b})", bold=desc.material != "metal")


def render_scene(
    objects: Sequence[tuple[ObjectDesc, tuple[int, int]]],
    agent_pos: tuple[int, int],
    agent_dir: int,
    size: int = 7,
    carrying: ObjectDesc | None = None,
    title: str | None = None,
) -> Group:
    """A grid of glyphs (two characters per cell) followed by a legend listing every object in words."""
    at = {tuple(pos): desc for desc, pos in objects}
    grid = Text()
    for y in range(size):
        for x in range(size):
            if x in (0, size - 1) or y in (0, size - 1):
                grid.append("██", WALL_STYLE)
            elif (x, y) == tuple(agent_pos):
                grid.append(ARROWS[agent_dir] + " ", Style(color="red", bold=True))
            elif (x, y) in at:
                desc = at[(x, y)]
                grid.append(GLYPHS[desc.type] + " ", object_style(desc))
            else:
                grid.append("· ", Style(color="grey35"))
        grid.append("\n")
    legend = Text()
    legend.append(f"agent {ARROWS[agent_dir]} at ({agent_pos[0]}, {agent_pos[1]}) facing {HEADINGS[agent_dir]}")
    if carrying is not None:
        legend.append(f", carrying the {carrying.words()}")
    legend.append("\n")
    for desc, pos in sorted(objects, key=lambda o: (o[1][1], o[1][0])):
        legend.append(f"{GLYPHS[desc.type]} ", object_style(desc))
        legend.append(f"{desc.words()} at ({pos[0]}, {pos[1]})\n")
    parts = ([Text(title, style="bold")] if title else []) + [grid, legend]
    return Group(*parts)
