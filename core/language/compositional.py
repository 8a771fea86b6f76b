"""Requests built from a small grammar of everyday speech: negation (of an attribute and of a whole noun phrase),
disjunction (of attributes and of whole noun phrases), conditions ("if you see a red ball, grab it") and hedges
("erm, maybe ..."), each paired with its canonical expression.

The template corpus (:mod:`robotask.core.language.corpus`) covers plain requests and answers; these families cover
the operators the reader knows, so that the T5 and the reader read them alike. Each family has training templates
and held-out templates that training never sees. Every target names each base task at most once (the decoder's
rule), so noun phrases that share an attribute are factored ("the yellow box or the yellow key": yellow AND (box OR
key)).
"""

from __future__ import annotations

import random
from collections.abc import Set as AbstractSet
from dataclasses import dataclass

from robotask.core.attributes import Vocabulary
from robotask.core.expr import And, Expr, Not, Or, Token
from robotask.core.language.corpus import (
    HELD_OUT_VERBS,
    VERBS,
    WRAPPERS_HELD_OUT,
    WRAPPERS_TRAIN,
    _colour_word,
)
from robotask.core.language.vocabulary import CORPUS_DETERMINERS, TEMPLATE_HEADS, TEMPLATE_PLURAL_HEADS


@dataclass(frozen=True)
class Templates:
    train: tuple[str, ...]
    held_out: tuple[str, ...]


# {np}/{np1}/{np2}: noun phrases; {a}/{x}/{x1}/{x2}: attribute words; {t}/{t1}/{t2}: type nouns; {ts}: plural type;
# {ps1}/{ps2}: plural noun phrases; {y}: a wanted value; {d}/{d2}: determiners; {verb}: a fetch verb.
ATTRIBUTE_NEGATION = Templates(
    train=(
        "{d} {t} that is not {x}",
        "{d} non-{x} {t}",
        "{d} non {x} {t}",
        "any {t} but the {x} one",
        "{d} {t}, just not {d2} {x} one",
        "{d} {t} but not {d2} {x} one",
        "a {t} that isn't {x}",
        "a {t}, not a {x} one",
        "{ts} are fine but not {x} ones",
        "{d} {t} that is not made of {x}",
        "any {t} apart from the {x} one",
        "{d} {t}, not {x}",
        "{d} {t} that's not {x} please",
        "a {t} that is anything but {x}",
    ),
    held_out=(
        "{d} {t} which isn't {x}",
        "{d} {t} except {d2} {x} one",
        "{d} {t} other than {x} ones",
        "{d} {t}, anything but {x}",
    ),
)
PHRASE_NEGATION = Templates(
    train=(
        "anything but {np}",
        "not {np}",
        "i don't want {np}",
        "anything except {np}",
        "anything apart from {np}",
        "everything except {ts} is fine",
        "i'd rather not have {np}, something else",
        "no {ts}, anything else",
        "something other than {np}",
        "don't bring {np}",
        "anything that isn't {np}",
        "i said no {ts}",
        "not {np} please",
        "anything else but {np}",
        "i don't need {np}",
        "no {ts} please",
        "never {np}",
        "never the {ts}",
    ),
    held_out=(
        "i do not want {np}",
        "anything besides {np}",
        "just not {np}",
        "anything, just not {np}",
        "i'd prefer not {np}",
    ),
)
DOUBLE_NEGATION = Templates(
    train=(
        "neither {np1} nor {np2}",
        "not {np1} and not {np2}",
        "anything except {np1} and {np2}",
        "no {ps1} and no {ps2}",
        "anything but {np1} or {np2}",
        "nothing {x1} or {x2}",
        "{d} {t} that is neither {x1} nor {x2}",
        "a {t} that isn't {x1} or {x2}",
        "{d} {t}, not {x1} or {x2}",
    ),
    held_out=(
        "anything other than {np1} or {np2}",
        "{d} {t}, not {x1} and not {x2}",
        "{d} {t} that is not {x1} nor {x2}",
    ),
)
ATTRIBUTE_DISJUNCTION = Templates(
    train=(
        "{d} {x1} or {x2} {t}",
        "{d} {t} that is either {x1} or {x2}",
        "any {t}, {x1} or {x2}",
        "{x1} or {x2}, any {t}",
        "either {d} {x1} or {d} {x2} {t}",
        "{d} {t} made of {x1} or {x2}",
        "{x1} or {x2}, whichever {t}",
        "{d} {x1} {t} or a {x2} one",
    ),
    held_out=("{d} {t}, either {x1} or {x2}", "{d} {t} that's {x1} or {x2}", "{x1} or {x2} {ts} are fine"),
)
TYPE_DISJUNCTION = Templates(  # {x}: the attribute both types share, or none
    train=(
        "{d} {x} {t1} or {t2}",
        "{d} {x} {t1} or else {d} {x} {t2}",
        "{d} {x} {t1} or {d} {x} {t2}",
        "{d} {t1} or {d} {t2}, {x}",
        "any {x} {t1} or {t2}",
        "{d} {t1} or {d} {t2}, as long as it is {x}",
    ),
    held_out=("{d} {x} {t1} or maybe {t2}", "either {d} {x} {t1} or {t2}"),
)
PHRASE_DISJUNCTION = Templates(
    train=(
        "{np1} or {np2}",
        "either {np1} or {np2}",
        "{np1} or else {np2}",
        "{np1} or {np2}, i don't mind which",
        "{np1}, or failing that {np2}",
        "{np1} or {np2}, whichever",
        "{np1} or otherwise {np2}",
        "{np1} or {np2} is fine",
    ),
    held_out=("{np1} or perhaps {np2}", "{np1}, or if not {np2}", "either {np1} or else {np2}"),
)
CONDITION = Templates(
    train=(
        "if there is {np}, {verb} it",
        "if you see {np}, {verb} it",
        "if you can find {np} {verb} it",
        "when you find {np}, {verb} it",
        "if {np} is there, {verb} it",
        "{verb} {np} if there is one",
        "if there's {np} please {verb} it",
        "in case you see {np}, {verb} it",
        "if you spot {np}, {verb} it",
    ),
    held_out=(
        "if there's {np} then {verb} it",
        "when you see {np} {verb} it",
        "{verb} {np} if you can see it",
        "if you can see {np}, {verb} it",
    ),
)
HEDGES = Templates(
    train=(
        "erm, {s}",
        "hmm {s}",
        "maybe {s}",
        "perhaps {s}",
        "i guess {s}",
        "i think {s}",
        "honestly {s}",
        "sorry, i meant {s}",
        "actually {s}",
        "um, i suppose {s}",
        "{s} if you would",
        "{s} if you can",
        "{s} would be nice",
        "{s} would be great",
        "{s}, thanks",
        "{s} cheers",
        "{s}?",
        "so yeah {s}",
    ),
    held_out=("well, i reckon {s}", "possibly {s}", "{s} if that's ok", "{s} would be lovely", "uh, {s} maybe"),
)
CORRECTION = Templates(  # {y}: the value wanted, {x}: another value of its class that is not
    train=(
        "{d} {y} {t}, not {d2} {x} one",
        "{d} {y} {t} not {d2} {x} one",
        "not {d2} {x} {t}, {d} {y} one",
        "{d} {y} one, not {d2} {x} one",
        "{d} {y} {t}, not {d2} {x} {t}",
        "{d} {y} {t} and not {d2} {x} one",
        "not {d2} {x} one, {d} {y} one",
    ),
    held_out=("{d} {y} {t}, rather than {d2} {x} one", "not {d2} {x} one but {d} {y} one"),
)
TYPE_NEGATION = Templates(
    train=(
        "something {x} that isn't a {t}",
        "{d} {x} thing, not a {t}",
        "anything {x} except a {t}",
        "{d} {x} one but not a {t}",
        "{d} {x} thing that is not a {t}",
        "something {x}, no {ts}",
    ),
    held_out=("{d} {x} object which is not a {t}", "something {x}, just not a {t}"),
)
VALUE_DISJUNCTION = Templates(
    train=(
        "either {x1} or {x2}",
        "something {x1} or {x2}",
        "anything {x1} or {x2}",
        "{x1} or {x2} please",
        "{d} {x1} or {x2} thing",
        "{x1} or {x2}, i don't mind",
        "something {x1} or something {x2}",
    ),
    held_out=("{x1} or else {x2}", "whatever is {x1} or {x2}"),
)
FAMILIES = {
    "attribute_negation": ATTRIBUTE_NEGATION,
    "phrase_negation": PHRASE_NEGATION,
    "double_negation": DOUBLE_NEGATION,
    "attribute_disjunction": ATTRIBUTE_DISJUNCTION,
    "type_disjunction": TYPE_DISJUNCTION,
    "phrase_disjunction": PHRASE_DISJUNCTION,
    "condition": CONDITION,
    "correction": CORRECTION,
    "type_negation": TYPE_NEGATION,
    "value_disjunction": VALUE_DISJUNCTION,
}
WORDS = [t for family in (*FAMILIES.values(), HEDGES) for t in (*family.train, *family.held_out)]
"""Every template, for the lexicon."""


def _plural(t: str) -> str:
    return t + ("es" if t.endswith("x") else "s")


class Phrases:
    """Noun phrases of one world, with the attribute values they name."""

    def __init__(self, voc: Vocabulary, rng: random.Random) -> None:
        self.voc, self.rng = voc, rng
        self.classes = {c.name: list(c.values) for c in voc.classes}

    def word(self, cls: str, value: str) -> str:
        return _colour_word(value, self.rng) if cls == "colour" else value

    def attributes(
        self, required: AbstractSet[str] = frozenset(), avoid: AbstractSet[str] = frozenset()
    ) -> dict[str, str]:
        """A random partial object description: class -> value, holding ``required`` classes, none of ``avoid``."""
        out = {}
        for cls, values in self.classes.items():
            if cls in avoid:
                continue
            if cls in required or self.rng.random() < 0.5:
                out[cls] = self.rng.choice(values)
        if not out:
            cls = self.rng.choice([c for c in self.classes if c not in avoid])
            out[cls] = self.rng.choice(self.classes[cls])
        return out

    def text(self, attrs: dict[str, str]) -> str:
        """A noun phrase naming exactly ``attrs``."""
        rng, d = self.rng, self.rng.choice(CORPUS_DETERMINERS)
        adjectives = [self.word(c, v) for c, v in attrs.items() if c != "type"]
        rng.shuffle(adjectives)
        head = attrs.get("type") or rng.choice(TEMPLATE_HEADS)
        if not adjectives:
            return f"{d} {head}"
        shape = rng.random()
        if shape < 0.6:
            return f"{d} {' '.join(adjectives)} {head}"
        if shape < 0.8 and "material" in attrs and len(adjectives) == 1:
            return f"{d} {head} made of {adjectives[0]}"
        if shape < 0.9 and attrs.get("type") is None and len(adjectives) == 1:
            return f"something {adjectives[0]}"
        return f"{d} {head} that is {' and '.join(adjectives)}"

    def plural(self, attrs: dict[str, str]) -> str:
        adjectives = [self.word(c, v) for c, v in attrs.items() if c != "type"]
        head = _plural(attrs["type"]) if "type" in attrs else self.rng.choice(TEMPLATE_PLURAL_HEADS)
        return " ".join([*adjectives, head])


def _conj(voc: Vocabulary, attrs: dict[str, str]) -> Expr:
    parts = [Token(voc.token_of(v)) for v in attrs.values()]
    return parts[0] if len(parts) == 1 else And(tuple(parts))


def _distinct(a: dict[str, str], b: dict[str, str]) -> bool:
    return not set(a.values()) & set(b.values())


def _attribute_negation(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    rng = p.rng
    cls = rng.choice([c for c in p.classes if c != "type"])
    if "made of" in template and cls != "material":
        return None
    base = p.attributes(required={"type"}, avoid={cls})
    x = rng.choice(p.classes[cls])
    t = base.pop("type")
    adjectives = " ".join(p.word(c, v) for c, v in base.items())
    noun = f"{adjectives} {t}".strip()
    text = template.format(d=d, d2=d2, t=noun, ts=f"{adjectives} {_plural(t)}".strip(), x=p.word(cls, x))
    expr: Expr = And((_conj(voc, {**base, "type": t}), Not(Token(voc.token_of(x)))))
    return text, expr


def _phrase_negation(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    attrs = p.attributes()
    if "{ts}" in template:
        return template.format(ts=p.plural(attrs)), Not(_conj(voc, attrs))
    return template.format(np=p.text(attrs)), Not(_conj(voc, attrs))


def _double_negation(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    rng = p.rng
    if "{np1}" in template or "{ps1}" in template:
        a, b = p.attributes(), p.attributes()
        if not _distinct(a, b):
            return None
        text = template.format(np1=p.text(a), np2=p.text(b), ps1=p.plural(a), ps2=p.plural(b))
        return text, And((Not(_conj(voc, a)), Not(_conj(voc, b))))
    cls = rng.choice([c for c in p.classes if c != "type"])
    if len(p.classes[cls]) < 3:
        return None  # not both values of a two-valued class: nothing would be left
    x1, x2 = rng.sample(p.classes[cls], 2)
    words = {"x1": p.word(cls, x1), "x2": p.word(cls, x2), "d": d}
    nots = And((Not(Token(voc.token_of(x1))), Not(Token(voc.token_of(x2)))))
    if "{t}" in template:
        t = rng.choice(p.classes["type"])
        return template.format(t=t, **words), And((Token(voc.token_of(t)), nots))
    return template.format(**words), nots


def _attribute_disjunction(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    rng = p.rng
    cls = rng.choice([c for c in p.classes if c != "type"])
    if "made of" in template and cls != "material":
        return None
    x1, x2 = rng.sample(p.classes[cls], 2)
    t = rng.choice(p.classes["type"])
    text = template.format(d=d, t=t, ts=_plural(t), x1=p.word(cls, x1), x2=p.word(cls, x2))
    return text, And((Token(voc.token_of(t)), Or((Token(voc.token_of(x1)), Token(voc.token_of(x2))))))


def _type_disjunction(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    rng = p.rng
    t1, t2 = rng.sample(p.classes["type"], 2)
    shared = p.attributes(avoid={"type"}) if rng.random() < 0.8 else {}
    x = " ".join(p.word(c, v) for c, v in shared.items())
    if not x and "{t2}, " in template:
        return None
    text = " ".join(template.format(d=d, x=x, t1=t1, t2=t2).split()).replace(" ,", ",").rstrip(", ")
    either: Expr = Or((Token(voc.token_of(t1)), Token(voc.token_of(t2))))
    return text, And((_conj(voc, shared), either)) if shared else either


def _phrase_disjunction(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    a, b = p.attributes(), p.attributes()
    if not _distinct(a, b):
        return None
    return template.format(np1=p.text(a), np2=p.text(b)), Or((_conj(voc, a), _conj(voc, b)))


def _correction(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    rng = p.rng
    cls = rng.choice([c for c in p.classes if c != "type"])
    y, x = rng.sample(p.classes[cls], 2)
    t = rng.choice(p.classes["type"])
    text = template.format(d=d, d2=d2, t=t, y=p.word(cls, y), x=p.word(cls, x))
    wanted = [Token(voc.token_of(y))] + ([Token(voc.token_of(t))] if "{t}" in template else [])
    return text, And((*wanted, Not(Token(voc.token_of(x)))))


def _type_negation(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    rng = p.rng
    cls = rng.choice([c for c in p.classes if c != "type"])
    x, t = rng.choice(p.classes[cls]), rng.choice(p.classes["type"])
    text = template.format(d=d, x=p.word(cls, x), t=t, ts=_plural(t))
    return text, And((Token(voc.token_of(x)), Not(Token(voc.token_of(t)))))


def _value_disjunction(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    rng = p.rng
    classes = [c for c in p.classes if c != "type"]
    c1, c2 = rng.choice(classes), rng.choice(classes)
    x1 = rng.choice(p.classes[c1])
    x2 = rng.choice([v for v in p.classes[c2] if v != x1])
    text = template.format(d=d, x1=p.word(c1, x1), x2=p.word(c2, x2))
    return text, Or((Token(voc.token_of(x1)), Token(voc.token_of(x2))))


def _condition(template: str, p: Phrases, voc: Vocabulary, d: str, d2: str) -> tuple[str, Expr] | None:
    rng = p.rng
    attrs = p.attributes()
    verb = rng.choice(["pick up", "grab", "get", "fetch", "bring", "take"])
    np = p.text(attrs).replace("the ", "a ", 1) if rng.random() < 0.5 else p.text(attrs)
    return template.format(np=np, verb=verb), _conj(voc, attrs)


FAMILY_EXAMPLES = {
    "attribute_negation": _attribute_negation,
    "phrase_negation": _phrase_negation,
    "double_negation": _double_negation,
    "attribute_disjunction": _attribute_disjunction,
    "type_disjunction": _type_disjunction,
    "phrase_disjunction": _phrase_disjunction,
    "correction": _correction,
    "type_negation": _type_negation,
    "value_disjunction": _value_disjunction,
    "condition": _condition,
}
"""How one request of each family is drawn from one of its templates."""


def family_example(family: str, template: str, p: Phrases, voc: Vocabulary) -> tuple[str, Expr] | None:
    """One request of ``family`` from ``template``, or None where the draw does not fit the template."""
    rng = p.rng
    d, d2 = rng.choice(CORPUS_DETERMINERS), rng.choice(["the", "a", "that"])
    if family not in FAMILY_EXAMPLES:
        raise ValueError(f"no family {family!r}")
    return FAMILY_EXAMPLES[family](template, p, voc, d, d2)


def wrapped(text: str, family: str, rng: random.Random, held_out: bool) -> str:
    """Sometimes a fetch wrapper around the request ("could you get ..."), sometimes a hedge."""
    if family not in ("condition",) and rng.random() < 0.4 and not text.startswith(("i ", "no ", "don't")):
        wrappers = WRAPPERS_HELD_OUT + WRAPPERS_TRAIN if held_out else WRAPPERS_TRAIN
        verbs = HELD_OUT_VERBS + VERBS if held_out else VERBS
        text = rng.choice(wrappers).format(verb=rng.choice(verbs), np=text)
    if rng.random() < 0.15:
        text = rng.choice(HEDGES.held_out if held_out else HEDGES.train).format(s=text)
    return text
