"""What to do and where: the verb of a request and the place that narrows its object, read before the object's
words go to the translator.

A request is a verb ("pick up", "go to", "put X next to Y", "drop it"), one or two object phrases, and at most one
place for the first object: relative to the agent's pose when the request was given ("on your left", "behind
you", "in front of you"; BabyAI's meaning) or by distance ("the nearest", "the closest": by the values, i.e. by
steps). The object phrases are what the translator reads; verbs robotask cannot carry out ("open", "toggle",
"push", ...) are refused by name, never turned into a pickup.

>>> read_task("go to the red ball").verb, read_task("go to the red ball").object_text
(<Verb.GO_TO: 'go to'>, 'the red ball')
>>> t = read_task("pick up a key on your left")
>>> t.verb, t.place, t.object_text
(<Verb.PICK_UP: 'pick up'>, <Place.LEFT: 'on your left'>, 'pick up a key')
>>> t = read_task("put the yellow key next to the purple box")
>>> t.verb, t.object_text, t.anchor_text
(<Verb.PUT_NEXT_TO: 'put next to'>, 'the yellow key', 'the purple box')
>>> read_task("toggle the red box").refused
'toggle'
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import Enum

from robotask.core.language.lexicon import edit_cost, zipf
from robotask.core.language.vocabulary import FETCH_VERBS_OF_TASKS, TASK_VERBS


class Verb(str, Enum):  # noqa: UP042 (str() stays the member name, as the code expects)
    """What the robot is asked to do with the object."""

    PICK_UP = "pick up"
    GO_TO = "go to"
    """Done when the agent faces the object (BabyAI's ``GoToInstr``)."""
    PUT_NEXT_TO = "put next to"
    """Pick the object up and drop it in a cell next to the anchor (BabyAI's ``PutNextInstr``)."""
    DROP = "drop"
    """Put down what the robot carries, in the cell in front of it."""
    OPEN = "open"
    """Toggle a door so that it is open (BabyAI's ``OpenInstr``): doors only."""


class Place(str, Enum):  # noqa: UP042 (str() stays the member name, as the code expects)
    """Where the object is: relative to the agent's pose when the request was given, or by distance."""

    LEFT = "on your left"
    RIGHT = "on your right"
    FRONT = "in front of you"
    BEHIND = "behind you"
    NEAREST = "the nearest"
    FARTHEST = "the farthest"
    """By steps from the agent's pose when the request was given, as the learned map of the room says."""
    NEXT_TO = "next to"
    """In a cell next to (above, below, left or right of) an object the anchor's words fit."""
    LEFTMOST = "the leftmost"
    RIGHTMOST = "the rightmost"
    TOP = "at the top"
    BOTTOM = "at the bottom"
    CORNER = "in a corner"
    """The last five as the picture shows the room (columns numbered left to right, rows top to bottom)."""

    @property
    def relative_to_agent(self) -> bool:
        return self in (Place.LEFT, Place.RIGHT, Place.FRONT, Place.BEHIND)

    @property
    def extreme(self) -> tuple[int, int] | None:
        """(axis, sign) of a place that picks the objects furthest along one axis of the picture."""
        return {Place.LEFTMOST: (0, -1), Place.RIGHTMOST: (0, 1), Place.TOP: (1, -1), Place.BOTTOM: (1, 1)}.get(self)


@dataclass(frozen=True)
class Task:
    """A request read for its verb and place; ``object_text`` (and ``anchor_text``) go to the translator."""

    verb: Verb
    object_text: str
    place: Place | None = None
    anchor_text: str | None = None
    refused: str | None = None
    """A verb robotask cannot carry out, as the request says it (None: the request can be tried)."""

    @property
    def held(self) -> bool:
        """Whether the object is what the robot carries ("put it next to the box", "put what you're holding by
        the key"): a put next to that needs no pickup.

        >>> read_task("put it next to the box").held, read_task("put the ball next to the box").held
        (True, False)
        """
        return self.verb is Verb.PUT_NEXT_TO and _HELD_OBJECT.fullmatch(self.object_text.lower().strip()) is not None

    @property
    def anchor_missing(self) -> bool:
        """Whether the anchor is a word that names nothing ("put the ball next to it"): asked about, not guessed."""
        return self.anchor_text is not None and _NO_ANCHOR.fullmatch(self.anchor_text.lower().strip()) is not None

    def describe(self, object_words: str | None = None, anchor_words: str | None = None) -> str:
        """The task in words, e.g. ``"go to a red ball on your left"``, with the object (and anchor) said as given
        (by default as the request says them).

        >>> read_task("pick up the nearest key").describe("a key")
        'pick up the nearest key'
        """
        if self.verb is Verb.DROP:
            return "drop what I carry"
        obj = object_words if object_words is not None else self.object_text
        anchor = anchor_words if anchor_words is not None else self.anchor_text
        if self.place in (Place.NEAREST, Place.FARTHEST, Place.LEFTMOST, Place.RIGHTMOST):
            obj = re.sub(r"^(?:an?|the) ", "", obj)
            obj = f"{self.place.value} {obj}"
        elif self.place is Place.NEXT_TO:
            obj = f"{obj} next to {anchor}"
        elif self.place is not None:
            obj = f"{obj} {self.place.value}"
        if self.verb is Verb.PUT_NEXT_TO:
            return f"put {obj} next to {anchor}"
        return f"{self.verb.value} {obj}"


_POLITE = (
    r"(?:(?:please|pls|now|ok(?:ay)?|hey|robot|could you|can you|would you|will you|i want you to|i'd like you to|"
    r"i would like you to|you can|you may|go ahead and|feel free to)[, ]+)*"
)
_GO_TO = re.compile(
    rf"^{_POLITE}(?:(?:go|walk|move|head|run|drive|navigate|come|get|travel|hurry|rush|dash|jog|stroll|"
    r"wander|proceed|step|pop|nip|scoot|zoom)(?: "
    r"(?:on|over|up|right|along|straight|back|down|across|off|quickly|directly))*"
    r" (?:to|towards|toward|up to|next to|close to|over to|near to|near|up close to)|(?:go (?:and "
    r")?)?(?:stand|wait|stop)"
    rf" (?:by|next to|beside|near|close to|at))\b\s*(?P<rest>.*)$|^{_POLITE}(?:approach|reach|visit|head for|make "
    rf"for|make your way(?: over)? to)\b\s*"
    r"(?P<rest2>.*)$"
)
_TAKE_AND_PUT = re.compile(
    rf"^{_POLITE}(?:take|grab|get|fetch|pick up|pick)\s+(?P<x>.+?)(?:\s+up)?\s+and\s+(?:then\s+)?"
    r"(?:put|place|drop|set|leave|move)\s+(?:it|that|this|them)(?:\s+down)?\s+"
    r"(?:(?<!your )(?<!the )(?:right|just|directly)\s+)?(?:next to|beside|by|alongside|close to|near|near to|"
    r"adjacent to)\s+(?P<y>.+)$"
)
"""'take the red key and put it next to the box': a put next to, said in two steps."""
_TYPED = [
    (r"\bgoto\b", "go to"),
    (r"\b(go|walk|move|head|run|get)\s+(?:too|ot|tp)\b", r"\1 to"),
    (r"\bto(t)\s+he\b", "to the"),
    (r"^got to\b", "go to"),
    (r"\binfront\b", "in front"),
    (r"\bnext?to\b", "next to"),
    (r"\b(?:nxt|nex|netx|enxt)\s+to\b", "next to"),
    (r"\bur\b", "your"),
    (r"\bu\b", "you"),
]
"""Words of the verbs and places as people type them fast ("goto", "go too", "nxt to", "on ur left", "behind u"):
read as the words they stand for, so that a verb is never lost to a typo (a lost "go to" would be a pickup)."""
_PUT_NEXT = re.compile(
    rf"^{_POLITE}(?:put|place|set|leave|move|bring|drop|carry|take)\s+(?P<x>.+?)\s+"
    r"(?:(?<!your )(?<!the )(?:right|just|directly)\s+)?"
    r"(?:next to|beside|by|alongside|close to|near|near to|adjacent to)\s+(?P<y>.+)$"
)
_HELD = (
    r"(?:it|that|this|them|that one|this one|the \w+|(?:the (?:thing|object|one|item)|what(?:ever)?)(?: that)?"
    r" you(?:'re| are|'ve| have)? (?:got|carrying|holding|have|hold|carry|picked up|are carrying|are holding))"
)
"""What the robot carries, as a request to drop it names it ("it", "the ball", "what you're holding")."""
_HELD_OBJECT = re.compile(
    r"(?:it|that|this|them|that one|this one|(?:the (?:thing|object|one|item)|what(?:ever)?)"
    r"(?: that)? you(?:'re| are|'ve| have)? (?:got|carrying|holding|have|hold|carry|picked up))"
)
_NO_ANCHOR = re.compile(r"(?:it|that|this|them|that one|this one|there|something|anything)")
_DROP = re.compile(
    rf"^{_POLITE}(?:(?:just )?let {_HELD} go|(?:drop|release|let go of|put down|set down|lay down|put)(?: {_HELD})?(?: "
    rf"down)?|"
    rf"(?:set|lay|place) {_HELD} down)(?: (?:now|here|there|on the floor|on the ground))?"
    r"[.!, ]*(?:(?:please|pls|plz|now|thanks|thank you|thx|ta|then)[.!, ]*)*$"
)
_REFUSED = re.compile(
    r"^" + _POLITE + r"(?P<verb>open|close|shut|toggle|push|pull|throw|toss|kick|unlock|lock|break|"
    r"look at|watch|point at|point to|touch|shake|hit|turn on|turn off|switch on|switch off|"
    r"paint|hide|stack|roll|spin|eat|wash|clean|swap|rotate|smash|destroy|open up|knock on|"
    r"move|lift up and throw)\b"
)
_PLACES = (
    (Place.LEFT, r"(?:on|to|at|by) your left(?: side| hand side)?|on the left of you|to the left of you|left of you"),
    (
        Place.RIGHT,
        r"(?:on|to|at|by) your right(?: side| hand side)?|on the right of you|to the right of you|right of you",
    ),
    (Place.FRONT, r"in front of you|ahead of you|right ahead|straight ahead|in front"),
    (Place.BEHIND, r"behind you|at your back|in back of you|back of you"),
)
_PICTURE = (
    (
        Place.LEFTMOST,
        r"\b(?:leftmost|left-most|(?:furthest|farthest|most) (?:to the )?left|on the far left|(?<=\bone )on the "
        r"left\b(?! of\b)|"
        r"left(?= one\b))\b",
    ),
    (
        Place.RIGHTMOST,
        r"\b(?:rightmost|right-most|(?:furthest|farthest|most) (?:to the )?right|on the far right|(?<=\bone )on the "
        r"right\b(?! of\b)|"
        r"right(?= one\b))\b",
    ),
    (Place.TOP, r"\s*(?:that is |which is )?\b(?:at the top|on top|topmost|at the top of the picture|top(?= one\b))\b"),
    (
        Place.BOTTOM,
        r"\s*(?:that is |which is )?\b(?:at the bottom|bottommost|at the bottom of the picture|"
        r"bottom(?= one\b))\b",
    ),
    (Place.CORNER, r"\s*(?:that is |which is )?\b(?:in the corner|in a corner)\b"),
)
_NEXT_TO = re.compile(
    r"\s*,?\s*(?:that is |which is |that's )?(?:(?<!your )(?<!the )\b(?:right|just|directly) )?"
    r"\b(?:next to|beside|near|by|close to|adjacent to)\s+"
    r"(?P<anchor>(?:the|a|an)\s.+)$"
)
_FARTHEST = re.compile(
    r"\b(?:farthest|furthest)(?: (?:one|away|from you|from me|away from you))?\b|"
    r"\bthat is (?:farthest|furthest)(?: away)?(?: from you)?\b"
)
_NEAREST = re.compile(
    r"\b(?:nearest|closest)(?: (?:one|to you))?\b|\bthat is (?:nearest|closest)(?: to you)?\b|"
    r"\b(?:nearest|closest) to (?:you|me)\b"
)


def _strip_place(text: str) -> tuple[str, Place | None, str | None]:
    """The object phrase without its place, the place, and the anchor phrase of "next to"."""
    found = _NEXT_TO.search(text)
    if found:
        return text[: found.start()].strip(" ,"), Place.NEXT_TO, found.group("anchor").strip(" ,")
    obj, place = strip_simple_place(text)
    return obj, place, None


def strip_simple_place(text: str) -> tuple[str, Place | None]:
    """The phrase without a place that needs no anchor (relative to the agent, in the picture, by distance), and
    that place (None: there is none)."""
    for place, pattern in (*_PLACES, *_PICTURE):
        found = re.search(
            rf"\s*,?\s*(?:that is |which is |that's |which's )?(?:right |just |directly |straight )?"
            rf"\b(?:{pattern})\b",
            text,
        )
        if found:
            return (text[: found.start()] + text[found.end() :]).strip(" ,"), place
    for place, regex in ((Place.NEAREST, _NEAREST), (Place.FARTHEST, _FARTHEST)):
        found = regex.search(text)
        if found:
            rest = (text[: found.start()] + text[found.end() :]).strip(" ,")
            return re.sub(r"\s+", " ", rest), place
    return text, None


_ANCHORLESS = re.compile(r"\b(?:next to|beside|near|close to|by)\s+(?:it|that|this|them|that one|this one|there)\b")


def anchorless(text: str) -> bool:
    """Whether ``text`` places its object next to something it does not name ("next to it"): that is asked about,
    not guessed.

    >>> anchorless("put the ball next to it"), anchorless("the key next to the box")
    (True, False)
    """
    return bool(_ANCHORLESS.search(text.lower()))


_INDIFFERENT = re.compile(
    r"\b(?:any|whichever|whatever)\b(?! (?:of them|one of))|\b(?:will do|is fine|is ok(?:ay)?|"
    r"(?:doesn't|does not|don't|do not) (?:matter|care)|no matter which|i don't mind which)\b"
)


def indifferent(text: str) -> bool:
    """Whether the words say that any object they fit will do ("any key", "whichever ball", "a box will do"):
    nothing to ask, the nearest is taken.

    >>> indifferent("go to any ball"), indifferent("a key will do"), indifferent("anything but the red key")
    (True, True, False)
    """
    return bool(_INDIFFERENT.search(text.lower()))


COMMON_ZIPF = 3.0
"""From this English word frequency on, a word is a word of its own rather than a typo of a verb."""


def _mend_verb(said: str) -> str:
    """The request with its verb mended where the verb (after any polite words) is one wrong, missing or swapped
    letter away from exactly one verb of going, putting or dropping and from no verb of fetching ("pur the key next
    to the ball", "dorp it", "wlak to the box"): a verb lost to a typo would turn the request into a pickup."""
    polite = re.match(_POLITE, said.lower())  # it matches the empty string too
    start = polite.end() if polite else 0
    found = re.match(r"[a-z]+", said[start:].lower())
    if found is None or len(found.group(0)) < 3:
        return said
    word = found.group(0)
    if (
        word in TASK_VERBS
        or word in FETCH_VERBS_OF_TASKS
        or any(edit_cost(word, v) is not None for v in FETCH_VERBS_OF_TASKS)
    ):
        return said
    verbs = [v for v in TASK_VERBS if edit_cost(word, v) is not None]
    if len(verbs) != 1 or zipf(word) >= COMMON_ZIPF:  # "come", "love": words of their own, not typos
        return said
    return said[:start] + verbs[0] + said[start + len(word) :]


def read_task(text: str) -> Task:
    """The verb, place and object phrases of ``text`` (see the module's examples). Matching ignores case and
    surrounding punctuation; the object phrases keep the person's words."""
    said = re.sub(r"\s+", " ", text.strip()).rstrip(".!")
    for typed, meant in _TYPED:
        said = re.sub(typed, meant, said, flags=re.IGNORECASE)
    said = _mend_verb(said)
    low = said.lower()
    refused = _REFUSED.match(low)
    put = _TAKE_AND_PUT.match(low) or _PUT_NEXT.match(low)
    if refused and not (put and refused.group("verb") == "move") and not _GO_TO.match(low):
        return Task(Verb.PICK_UP, said, refused=refused.group("verb"))
    if put:
        obj, place = strip_simple_place(said[put.start("x") : put.end("x")])
        return Task(Verb.PUT_NEXT_TO, obj, place, said[put.start("y") : put.end("y")].strip(" ,"))
    if _DROP.match(low):
        return Task(Verb.DROP, "")
    go = _GO_TO.match(low)
    if go:
        group = "rest" if go.group("rest") is not None else "rest2"
        obj, place, anchor = _strip_place(said[go.start(group) :].strip())
        return Task(Verb.GO_TO, obj, place, anchor)
    obj, place, anchor = _strip_place(said)
    return Task(Verb.PICK_UP, obj, place, anchor)
