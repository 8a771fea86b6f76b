"""A request as the loop carries it out: a verb, the object's part (what the words fit and where) and, for put next
to, the anchor's part. Every verb goes through the one interaction loop (:mod:`robotask.core.loop.interaction`)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from robotask.core.attributes import Vocabulary
from robotask.core.expr import Expr, Or, Token, canonical
from robotask.core.language.mission import DoorClause
from robotask.core.language.task import Place, Verb, indifferent

if TYPE_CHECKING:
    from robotask.core.language.model import Translation


@dataclass(frozen=True)
class Part:
    """One object of a request: what the words fit, and the place they say it is in."""

    expr: Expr
    place: Place | None = None
    anchor: Expr | None = None
    """The anchor of a ``next to`` place ("the key next to the box")."""
    any_will_do: bool = False
    """The words say any object they fit will do ("any key", "a box will do"): the nearest, nothing asked."""


@dataclass(frozen=True)
class Request:
    """What to do: ``verb`` with the object ``obj`` (None: what the robot holds) and, for put next to, ``anchor``
    (None there: the words did not name one, and the loop asks)."""

    verb: Verb
    obj: Part | None
    anchor: Part | None = None
    door: DoorClause | None = None
    """The door the request names ("open the red door"; ``obj`` is None then)."""
    anchor_door: DoorClause | None = None
    """The door a put next to names as its anchor ("put the ball next to the red door")."""

    @property
    def held(self) -> bool:
        """The object is what the robot carries (drop; "put it next to the box")."""
        return self.obj is None and self.door is None

    def narrowed(self, which: str, expr: Expr) -> Request:
        """The request with the part ``which`` ('obj' or 'anchor') narrowed to ``expr``."""
        part = getattr(self, which)
        return replace(self, **{which: replace(part, expr=expr)})


def anything(voc: Vocabulary) -> Expr:
    """Any object at all ("anything"; BabyAI's "the object"): one of the types."""
    return Or(tuple(Token(t) for t, c in voc.token_class.items() if c == "type"))


def request_of(tr: Translation, voc: Vocabulary) -> Request | None:
    """The request a translation reads (None: it names no object to act on)."""
    task = tr.task
    expr = anything(voc) if tr.no_preference else tr.expression
    if task is None:
        return (
            None
            if expr is None
            else Request(Verb.PICK_UP, Part(canonical(expr, voc), any_will_do=indifferent(tr.text)))
        )
    if task.verb is Verb.DROP:
        return Request(Verb.DROP, None)
    obj = None
    if not task.held:
        if expr is None:
            return None
        anchor = canonical(tr.anchor, voc) if task.place is Place.NEXT_TO and tr.anchor is not None else None
        obj = Part(canonical(expr, voc), task.place, anchor, indifferent(task.object_text))
    anchor_part = None
    if task.verb is Verb.PUT_NEXT_TO and tr.anchor is not None:
        anchor_part = Part(canonical(tr.anchor, voc), tr.anchor_place, any_will_do=indifferent(task.anchor_text or ""))
    return Request(task.verb, obj, anchor_part)
