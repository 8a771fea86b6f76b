"""The vocabulary of each world: attribute classes, their values, base-task tokens and question wording."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from itertools import product

from robotask.core.errors import InvalidInput

TOKEN_PREFIX = "pickup_"


@dataclass(frozen=True)
class AttributeClass:
    """One class of object attributes (type, colour, material) and how to ask about it."""

    name: str
    values: tuple[str, ...]
    question_noun: str

    def question(self, options: list[str]) -> str:
        """Ask which of ``options`` the user wants.

        >>> COLOUR_TWO.question(["red", "blue"])
        'Which colour would you like: red or blue?'
        """
        if len(options) == 1:
            listed = options[0]
        else:
            listed = ", ".join(options[:-1]) + " or " + options[-1]
        return f"Which {self.question_noun} would you like: {listed}?"


@dataclass(frozen=True, order=True)
class ObjectDesc:
    """A goal object descriptor: what the agent has picked up (material is None in the two-attribute world)."""

    type: str
    colour: str
    material: str | None = None

    def get(self, cls: str) -> str | None:
        """The value of attribute class ``cls``."""
        return getattr(self, cls)

    def value(self, cls: str) -> str:
        """The value of a class the object has (a material in the two-attribute world is an error)."""
        found = getattr(self, cls)
        if found is None:
            raise ValueError(f"the {self.words()} has no {cls}")
        return found

    def words(self) -> str:
        """The object in words, e.g. ``"red metal ball"``."""
        parts = [self.colour] + ([self.material] if self.material else []) + [self.type]
        return " ".join(parts)

    def as_dict(self) -> dict[str, str | None]:
        return {"type": self.type, "colour": self.colour, "material": self.material}


TYPE = AttributeClass("type", ("box", "ball", "key"), "object")
COLOUR_TWO = AttributeClass("colour", ("red", "green", "blue", "purple", "yellow", "grey"), "colour")
COLOUR_THREE = AttributeClass("colour", ("red", "green", "blue"), "colour")
MATERIAL = AttributeClass("material", ("metal", "plastic"), "material")


@dataclass(frozen=True)
class Vocabulary:
    """Everything a world can talk about: its attribute classes, goals and base tasks."""

    world: str
    classes: tuple[AttributeClass, ...]

    @cached_property
    def class_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.classes)

    def attribute_class(self, name: str) -> AttributeClass:
        for c in self.classes:
            if c.name == name:
                return c
        raise KeyError(f"the {self.world}-attribute world has no attribute class {name!r}")

    @cached_property
    def tokens(self) -> tuple[str, ...]:
        """Base-task tokens in a fixed order: types, colours, then materials."""
        return tuple(TOKEN_PREFIX + v for c in self.classes for v in c.values)

    @cached_property
    def token_class(self) -> dict[str, str]:
        """Which attribute class each token belongs to."""
        return {TOKEN_PREFIX + v: c.name for c in self.classes for v in c.values}

    @cached_property
    def goals(self) -> tuple[ObjectDesc, ...]:
        """All goal objects of the world, in a fixed order."""
        types, colours = self.classes[0].values, self.classes[1].values
        if len(self.classes) == 2:
            return tuple(ObjectDesc(t, c) for t, c in product(types, colours))
        return tuple(ObjectDesc(t, c, m) for t, c, m in product(types, colours, self.classes[2].values))

    @cached_property
    def goal_index(self) -> dict[ObjectDesc, int]:
        return {g: i for i, g in enumerate(self.goals)}

    def token_of(self, value: str) -> str:
        return TOKEN_PREFIX + value

    def value_of(self, token: str) -> str:
        if token not in self.token_class:
            raise KeyError(f"{token!r} is not a base task of the {self.world}-attribute world")
        return token[len(TOKEN_PREFIX) :]

    def satisfies(self, goal: ObjectDesc, token: str) -> bool:
        """Whether ``goal`` belongs to the base task ``token``."""
        return goal.get(self.token_class[token]) == self.value_of(token)

    def membership(self) -> list[list[bool]]:
        """``membership()[t][g]``: whether goal g belongs to base task t."""
        return [[self.satisfies(g, t) for g in self.goals] for t in self.tokens]

    def full_expression_tokens(self, goal: ObjectDesc) -> list[str]:
        """The tokens naming ``goal`` completely, in class order."""
        return [self.token_of(goal.value(c)) for c in self.class_names]


TWO = Vocabulary("two", (TYPE, COLOUR_TWO))
THREE = Vocabulary("three", (TYPE, COLOUR_THREE, MATERIAL))
CLASS_NAMES = THREE.class_names
"""Every attribute class of any world, in class order."""
WORLDS: dict[str, Vocabulary] = {"two": TWO, "three": THREE}


def unknown_world(world: object) -> InvalidInput:
    """The error of a world name that is none of :data:`WORLDS`."""
    return InvalidInput(f"unknown world {world!r}: choose {' or '.join(repr(w) for w in WORLDS)}")


def vocabulary(world: str) -> Vocabulary:
    """The vocabulary of ``world`` (``"two"`` or ``"three"``)."""
    try:
        return WORLDS[world]
    except KeyError:
        raise unknown_world(world) from None
