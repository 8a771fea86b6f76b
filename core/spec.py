"""The world specification: which attributes, how big a room, how many objects, how many steps."""

from __future__ import annotations

from dataclasses import dataclass, field

from robotask.core.attributes import WORLDS as VOCABULARIES
from robotask.core.attributes import Vocabulary, unknown_world, vocabulary
from robotask.core.errors import InvalidInput

THESIS_ROOM = 5
"""The thesis' room: 5x5 cells inside the walls."""
MIN_ROOM, MAX_ROOM = 2, 18
MAX_SEED = 2**32 - 1
"""The largest seed any command takes (numpy's and minigrid's generators are seeded from it)."""
WORLDS = tuple(VOCABULARIES)
"""The worlds: two attribute classes (type x colour) or three (type x colour x material)."""
SETTINGS = ("random", "1", "2", "3", "4")
"""Distractor settings: random, or 1-4 = at least that many distractors share the wanted object's value of the
ambiguity class (the thesis' settings)."""
DISTRIBUTIONS = ("flat", "skewed")
"""The simulated user's preference distributions of a class (the thesis' Table 4.4)."""


def default_distractors(room: int) -> int:
    """The thesis' four distractors in rooms up to 5x5; one per row in bigger rooms (8 in 8x8, 12 in 12x12)."""
    return 4 if room <= THESIS_ROOM else room


def default_budget(room: int) -> int:
    """Four steps per row: the thesis' 20 in its 5x5 room, 32 in 8x8, 48 in 12x12."""
    return 4 * room


@dataclass(frozen=True)
class WorldSpec:
    """One pickup world: attribute classes (``world``: 'two' or 'three'), room size inside the walls, distractors
    beside the goal object and the step budget of an episode. Frozen and passed explicitly to everything that
    depends on it; ``WorldSpec()`` is the thesis' two-attribute world."""

    world: str = "two"
    room: int = THESIS_ROOM
    distractors: int = field(default=-1)
    """-1: :func:`default_distractors` of the room."""
    budget: int = field(default=-1)
    """-1: :func:`default_budget` of the room."""

    def __post_init__(self) -> None:
        if self.world not in WORLDS:
            raise unknown_world(self.world)
        if not (isinstance(self.room, int) and MIN_ROOM <= self.room <= MAX_ROOM):
            raise InvalidInput(f"a room is {MIN_ROOM} to {MAX_ROOM} cells wide, not {self.room!r}")
        if self.distractors == -1:
            object.__setattr__(self, "distractors", default_distractors(self.room))
        if self.budget == -1:
            object.__setattr__(self, "budget", default_budget(self.room))
        if not (isinstance(self.distractors, int) and 0 <= self.distractors <= self.room * self.room - 2):
            raise InvalidInput(
                f"a {self.room}x{self.room} room holds 0 to {self.room * self.room - 2} distractors "
                f"(beside the goal and the agent), not {self.distractors!r}"
            )
        if not (isinstance(self.budget, int) and self.budget >= 1):
            raise InvalidInput(f"the step budget is a positive number of steps, not {self.budget!r}")

    @property
    def grid(self) -> int:
        """The grid's side, walls included."""
        return self.room + 2

    @property
    def voc(self) -> Vocabulary:
        return vocabulary(self.world)

    @property
    def is_thesis_room(self) -> bool:
        return (self.room, self.distractors, self.budget) == (THESIS_ROOM, 4, 20)

    def as_dict(self) -> dict[str, int | str]:
        return {"world": self.world, "room": self.room, "distractors": self.distractors, "budget": self.budget}

    def label(self) -> str:
        """E.g. ``'8x8 room, 8 distractors, 32 steps'``."""
        return f"{self.room}x{self.room} room, {self.distractors} distractors, {self.budget} steps"

    @classmethod
    def from_dict(cls, d: dict) -> WorldSpec:
        return cls(str(d["world"]), int(d["room"]), int(d["distractors"]), int(d["budget"]))
