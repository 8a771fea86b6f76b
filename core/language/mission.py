"""BabyAI's grammar of missions: sequences of clauses, and the clauses that name a door.

BabyAI joins two instructions in three ways (``minigrid.envs.babyai.core.verifier``), and nests them one deep:
"A, then B" (A first), "A after you B" (B first) and "A and B" (both, in any order; robotask does A first). The
sides of a "then" or an "after you" may each be an "and" of two clauses. A clause is a request the reader knows
("pick up the red ball", "put the key next to the box") or one that names a door ("open the red door", "go to a
door on your left"): doors are not objects of the learned base tasks, so a door clause is carried out on the
doors the agent has seen.

>>> clauses("pick up a key, then open the red door")
['pick up a key', 'open the red door']
>>> clauses("put the ball next to the box after you go to the grey key and open a door")
['go to the grey key', 'open a door', 'put the ball next to the box']
>>> door_clause("open the door on your left")
DoorClause(verb=<Verb.OPEN: 'open'>, colour=None, place=<Place.LEFT: 'on your left'>)
>>> door_clause("go to the red ball") is None
True
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from robotask.core.attributes import COLOUR_TWO
from robotask.core.language.task import Place, Verb, strip_simple_place

_THEN = re.compile(r"\s*,\s*then\s+|\s+and then\s+|\s*,\s*and then\s+|\s+then\s+")
_AFTER = re.compile(r"\s+after you\s+")
_AND = re.compile(r"\s*,?\s+and\s+(?=(?:go to|pick up|open|put)\s+(?!(?:it|them|that|this)\b))")
"""An "and" that joins two clauses: the words after it start a request of their own ("and put it next to the
box" goes on with the same object: one request)."""
_DOOR = re.compile(rf"^(?:the|a|an)\s+(?:(?P<colour>{'|'.join(COLOUR_TWO.values)})\s+)?door\b(?P<rest>.*)$")
"""A door as an object phrase: "the red door", "a door on your left"."""
_DOOR_VERB = re.compile(r"^(?P<verb>open|go to)\s+(?P<door>.*)$")


def clauses(mission: str) -> list[str]:
    """The clauses of ``mission`` in the order robotask carries them out (see the module's examples); a mission
    of one request is a list of one."""
    said = re.sub(r"\s+", " ", mission.strip()).rstrip(".!").strip()
    then = _THEN.split(said, maxsplit=1)
    if len(then) == 2:
        first, second = then
    else:
        after = _AFTER.split(said, maxsplit=1)
        first, second = (after[1], after[0]) if len(after) == 2 else (said, "")
    return [part.strip(" ,") for side in (first, second) if side for part in _AND.split(side)]


@dataclass(frozen=True)
class DoorClause:
    """A clause whose object is a door: open it, or go to it (face it), by colour and place (as the anchor of a put
    next to, its verb is put next to)."""

    verb: Verb
    colour: str | None
    place: Place | None


def door_clause(text: str) -> DoorClause | None:
    """The door clause ``text`` is (None: its object is not a door)."""
    found = _DOOR_VERB.match(re.sub(r"\s+", " ", text.strip().lower()).rstrip(".!"))
    door = door_object(found.group("door")) if found is not None else None
    if found is None or door is None:
        return None
    return DoorClause(Verb.OPEN if found.group("verb") == "open" else Verb.GO_TO, *door)


def door_object(words: str) -> tuple[str | None, Place | None] | None:
    """The colour and place of the door an object phrase names ("the red door on your left"; None for either
    where the words leave it open), or None where the phrase names no door, or more than a door and a place
    relative to the agent."""
    found = _DOOR.match(re.sub(r"\s+", " ", words.strip().lower()).rstrip(".!"))
    if found is None:
        return None
    rest, place = strip_simple_place(found.group("rest"))
    if rest.strip(" ,") or (place is not None and not place.relative_to_agent):
        return None
    return found.group("colour"), place
