"""The loop's words: a reading said back, an expression described, why a pick was made, how to change it, and
whether a reply turns a pick down."""

from __future__ import annotations

from typing import TYPE_CHECKING

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.expr import And, Expr, Not, Or, Token, canonical
from robotask.core.language.task import Place, Verb
from robotask.core.language.vocabulary import REJECTIONS
from robotask.core.questions import differing_classes, options

if TYPE_CHECKING:
    from robotask.core.loop.request import Part, Request


def how_to_correct(picked: ObjectDesc, cands: list[ObjectDesc], voc: Vocabulary) -> str:
    """How to change a pick, with an example drawn from the other candidates ("say 'no, the blue one' to change
    it")."""
    for cls in differing_classes(cands, voc):
        other = next((v for v in options(cands, cls, voc) if v != picked.get(cls)), None)
        if other is not None:
            example = f"no, the {other}" if voc.attribute_class(cls).name == "type" else f"no, the {other} one"
            return f'Say "{example}" to change it.'
    return 'Say "no" to change it.'


def is_rejection(reply: str) -> bool:
    """Whether ``reply`` turns down a pick ("no", "no, the blue one", "wrong", "not that one")."""
    words = reply.strip().lower().replace(",", " ").split()
    return bool(words) and (words[0] in REJECTIONS or " ".join(words[:2]) in REJECTIONS)


def correction_text(reply: str) -> str:
    """The part of a rejection that says what was wanted ("no, the blue one" -> "the blue one")."""
    words = reply.strip().replace(",", " ").split()
    while words and words[0].lower() in ("no", "nope", "wrong", "not", "that", "this", "n", "i", "wanted", "want"):
        words.pop(0)
    return " ".join(words)


def describe_expression(expr: Expr, voc: Vocabulary) -> str:
    """Words for an expression: ``pickup_purple AND pickup_key`` -> "a purple key"."""

    def words(e: Expr) -> str:
        if isinstance(e, Token):
            return voc.value_of(e.name)
        if isinstance(e, Not):
            return "non-" + words(e.operand)
        if isinstance(e, Or):
            return " or ".join(words(o) for o in e.operands)
        parts = sorted(
            e.operands, key=lambda o: 1 if isinstance(o, Token) and voc.token_class.get(o.name) == "type" else 0
        )
        return " ".join(words(o) for o in parts)

    text = words(expr)
    if not any(
        isinstance(t, Token) and voc.token_class.get(t.name) == "type"
        for t in ([expr] if isinstance(expr, Token) else getattr(expr, "operands", ()))
    ):
        text += " object"
    return ("an " if text[0] in "aeiou" else "a ") + text


def say_expression(expr: Expr, voc: Vocabulary) -> str:
    """A reading in words, for confirmation: "a box or a key", "anything but the purple ball", "a ball that is
    not red"."""

    def noun_phrase(tokens: list[Token], article: bool = True) -> str:
        values = [voc.value_of(t.name) for t in tokens]
        types = [v for t, v in zip(tokens, values) if voc.token_class.get(t.name) == "type"]
        adjectives = [v for t, v in zip(tokens, values) if voc.token_class.get(t.name) != "type"]
        text = " ".join(adjectives + (types or ["one" if adjectives else "thing"]))
        return (("an " if text[0] in "aeiou" else "a ") + text) if article else text

    def words(e: Expr) -> str:
        if isinstance(e, Token):
            return noun_phrase([e])
        if isinstance(e, Not):
            return "anything but " + words(e.operand)
        if isinstance(e, Or):
            tokens = [o for o in e.operands if isinstance(o, Token)]
            if len(tokens) == len(e.operands):
                values = [voc.value_of(o.name) for o in tokens]
                return (
                    "something " + " or ".join(values)
                    if not any(voc.token_class[o.name] == "type" for o in tokens)
                    else " or ".join(words(o) for o in e.operands)
                )
            return " or ".join(words(o) for o in e.operands)
        tokens = [o for o in e.operands if isinstance(o, Token)]
        rest = [o for o in e.operands if not isinstance(o, Token)]
        text = noun_phrase(tokens) if tokens else "something"
        clauses = []
        for r in rest:
            if isinstance(r, Not):
                clauses.append(
                    "not " + (voc.value_of(r.operand.name) if isinstance(r.operand, Token) else words(r.operand))
                )
            elif isinstance(r, Or) and all(isinstance(o, Token) for o in r.operands):
                clauses.append(" or ".join(voc.value_of(o.name) for o in r.operands if isinstance(o, Token)))
            else:
                clauses.append(words(r))
        return text + ("" if not clauses else " that is " + " and ".join(clauses))

    return words(canonical(expr, voc))


def named_classes(expr: Expr, voc: Vocabulary) -> list[str]:
    """The classes whose value ``expr`` states outright: its tokens, or those of a top-level AND (a value under
    NOT or inside OR names no single value)."""
    parts = expr.operands if isinstance(expr, And) else (expr,)
    return [voc.token_class[p.name] for p in parts if isinstance(p, Token)]


def describe_request(request: Request, voc: Vocabulary) -> str:
    """A request in words, as understood: "go to a ball", "put a blue ball next to a key on your left", "put what
    I carry next to a box", "drop what I carry"."""

    def part(p: Part | None) -> str:
        if p is None:
            return "what I carry"
        words = "an object" if _is_anything(p.expr, voc) else say_expression(p.expr, voc)
        if p.any_will_do and words.startswith(("a ", "an ")):
            words = "any " + words.split(" ", 1)[1]
        if p.place in (Place.NEAREST, Place.FARTHEST, Place.LEFTMOST, Place.RIGHTMOST):
            return f"{p.place.value} {words.split(' ', 1)[1] if words.startswith(('a ', 'an ')) else words}"
        if p.place is Place.NEXT_TO:
            return f"{words} next to {say_expression(p.anchor, voc) if p.anchor is not None else 'it'}"
        return words if p.place is None else f"{words} {p.place.value}"

    if request.verb is Verb.DROP:
        return "drop what I carry"
    if request.verb is Verb.PUT_NEXT_TO:
        anchor = part(request.anchor) if request.anchor is not None else "an object you will name"
        return f"put {part(request.obj)} next to {anchor}"
    if request.verb is Verb.PICK_UP and request.obj is not None and request.obj.place is None:
        return part(request.obj)  # a plain pickup reads as the thesis' loop always said it
    return f"{request.verb.value} {part(request.obj)}"


def _is_anything(expr: Expr, voc: Vocabulary) -> bool:
    """Whether ``expr`` is any object at all (one of the types)."""
    types = {t for t, c in voc.token_class.items() if c == "type"}
    return isinstance(expr, Or) and {o.name for o in expr.operands if isinstance(o, Token)} == types
