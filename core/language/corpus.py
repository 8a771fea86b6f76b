"""The translator's corpus: what people type, paired with canonical Boolean expressions.

Phrasings are built from templates (a wrapper around a noun phrase). Whole templates are held out: the held-out
set uses wrappers and noun-phrase patterns that never occur in training, so its accuracy predicts what a new user
sees. The lexicon of known words (used to name words the world does not know) is the union of every word list here.
"""

from __future__ import annotations

import random
import re
from dataclasses import dataclass

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.expr import And, Expr, Not, Or, Token, canonical
from robotask.core.language.vocabulary import (
    CORPUS_DETERMINERS,
    FILLERS,
    GENERIC_NOUNS,
)

NO_PREFERENCE = "ANY"  # the target of "either", "any", "I don't mind": no constraint

VERBS = [
    "pick up",
    "grab",
    "get",
    "fetch",
    "bring",
    "bring me",
    "hand me",
    "pass me",
    "give me",
    "take",
    "retrieve",
    "collect",
    "lift",
    "pass",
    "hand",
]
HELD_OUT_VERBS = ["get me", "fetch me", "pick out"]
WRAPPERS_TRAIN = [
    "{verb} {np}",
    "please {verb} {np}",
    "{verb} {np} please",
    "could you {verb} {np}",
    "can you {verb} {np}",
    "would you {verb} {np}",
    "i want {np}",
    "i need {np}",
    "i'd like {np}",
    "can i have {np}",
    "could you please {verb} {np}",
    "{verb} {np} for me",
    "i want you to {verb} {np}",
    "go and {verb} {np}",
    "robot, {verb} {np}",
    "{np} please",
    "{np}",
    "now {verb} {np}",
]
WRAPPERS_HELD_OUT = [
    "would you please {verb} {np}",
    "i would like {np}",
    "can you please {verb} {np} for me",
    "hey robot {verb} {np}",
    "i'd like you to {verb} {np}",
    "please could you {verb} {np}",
]
# noun-phrase patterns over slots: {c} colour, {m} material, {t} type noun, {n} generic noun, {d} determiner
NP_TRAIN = {
    "full": [
        "{d} {c} {m} {t}",
        "{d} {m} {c} {t}",
        "{d} {t} that is {c} and {m}",
        "{d} {c} {t} made of {m}",
        "{d} {c} {t}",
        "{d} {t} that is {c}",
        "{d} {t} which is {c}",
        "{d} {c} coloured {t}",
    ],
    "partial": [
        "{d} {t}",
        "{d} {c} {n}",
        "{d} {m} {n}",
        "{d} {c} {m} {n}",
        "{d} {n} that is {c}",
        "{d} {m} {t}",
        "{d} {t} made of {m}",
        "{d} {n} made of {m}",
        "{d} {c} {t}",
    ],
}
NP_HELD_OUT = {
    "full": ["{d} {t}, the {c} {m} one", "{d} {t} in {c}", "{d} {m} {t} that is {c}"],
    "partial": ["{d} {t} thing", "{d} {n} in {c}", "{d} {n} which is {m}", "{d} {c} {m} {n} please"],
}
ANSWERS_TRAIN = [
    "{v}",
    "the {v} one",
    "{v} please",
    "{v} one",
    "the {v}",
    "{v}, please",
    "i want {v}",
    "i'd like {v}",
    "{v} i think",
    "make it {v}",
    "the {v} one please",
]
ANSWERS_HELD_OUT = ["{v} thanks", "definitely {v}", "i want the {v} one", "{v} one please"]
NO_PREFERENCE_TRAIN = [
    "either",
    "any",
    "either one",
    "any of them",
    "i don't mind",
    "whichever",
    "doesn't matter",
    "either is fine",
    "anything is fine",
    "i don't care",
]
NO_PREFERENCE_HELD_OUT = ["any one", "whichever one", "either will do", "it doesn't matter"]
DISJUNCTION_TRAIN = [
    "{d} {c1} or {c2} {t}",
    "{d} {c1} or the {c2} {t}",
    "{d} {c1} {t} or the {c2} {t}",
    "{d} {t} that is {c1} or {c2}",
    "either {d} {c1} or the {c2} {t}",
    "{d} {t}, {c1} or {c2}",
    "{d} {c1} {t} or {d} {c2} {t}",
    "{d} {t} which is {c1} or {c2}",
    "{d} {t} in {c1} or {c2}",
    # one-anaphora: "one" after a colour is not only negation's ("anything but the red one")
    "{d} {c1} one or {d} {c2} one",
    "either the {c1} one or the {c2} one",
    "{d} {c1} or {d} {c2} one",
]
DISJUNCTION_HELD_OUT = ["a {t} that is {c1} or else {c2}", "{d} {c1} {t} or {d} {c2} one"]
NEGATION_TRAIN = [
    "something other than {d} {t}",
    "{d} {t} other than the {c} one",
    "any {t} other than {d} {c} one",
    "{d} {t} that is not {c}",
    "anything but {d} {c} one",
    "{d} {t} not the {c} one",
    "no {c} {t}s, any other {t}",
    "{d} {t} that isn't {c}",
    "anything but {d} {t}",
    "anything but {c}",
    "{d} non {c} {t}",
    "any {t} except {d} {c} one",
    "{d} {t} but not {c}",
    "anything except {d} {t}",
    "{d} {t} which is not {c}",
    "not {d} {t}",
]
NEGATION_HELD_OUT = ["{d} {t} that's not {c}", "anything other than {d} {t}", "any {t} but not the {c} one"]


PLACEHOLDERS = {
    "v",
    "c",
    "m",
    "t",
    "n",
    "d",
    "d2",
    "np",
    "np1",
    "np2",
    "verb",
    "c1",
    "c2",
    "x",
    "x1",
    "x2",
    "t1",
    "t2",
    "ts",
    "ps1",
    "ps2",
    "s",
    "y",
}


def _words(*chunks: list[str] | dict) -> set[str]:
    out: set[str] = set()
    for chunk in chunks:
        items = [x for v in chunk.values() for x in v] if isinstance(chunk, dict) else chunk
        for item in items:
            out.update(w for w in re.findall(r"[a-z']+", item.lower()) if w not in PLACEHOLDERS)
    return out


@dataclass(frozen=True)
class Example:
    text: str
    target: str  # canonical expression, or NO_PREFERENCE
    family: str


def _tok(voc: Vocabulary, value: str) -> Token:
    return Token(voc.token_of(value))


def _conj(voc: Vocabulary, values: list[str]) -> Expr:
    parts = [_tok(voc, v) for v in values]
    return canonical(parts[0] if len(parts) == 1 else And(tuple(parts)), voc)


def _colour_word(colour: str, rng: random.Random) -> str:
    return "gray" if colour == "grey" and rng.random() < 0.5 else colour


def typo(word: str, rng: random.Random) -> str:
    """One random character edit: insert, delete, substitute or swap neighbours."""
    letters = "abcdefghijklmnopqrstuvwxyz"
    i = rng.randrange(len(word))
    kind = rng.randrange(4)
    if kind == 0:
        return word[:i] + rng.choice(letters) + word[i:]
    if kind == 1 and len(word) > 3:
        return word[:i] + word[i + 1 :]
    if kind == 2:
        return word[:i] + rng.choice(letters) + word[i + 1 :]
    if i < len(word) - 1:
        return word[:i] + word[i + 1] + word[i] + word[i + 2 :]
    return word + rng.choice(letters)


def noise(text: str, rng: random.Random, typo_rate: float = 0.15, filler_rate: float = 0.1) -> str:
    """Casing, punctuation, extra spaces, sometimes a filler word and sometimes a one-character typo in a word of
    four letters or more."""
    words = text.split()
    if rng.random() < filler_rate:
        words.insert(rng.randrange(len(words) + 1), rng.choice(FILLERS))
    if rng.random() < typo_rate:
        long = [i for i, w in enumerate(words) if len(w) >= 4 and w.isalpha()]
        if long:
            i = rng.choice(long)
            words[i] = typo(words[i], rng)
    sep = "  " if rng.random() < 0.1 else " "
    text = sep.join(words)
    r = rng.random()
    if r < 0.15:
        text = text.upper()
    elif r < 0.35:
        text = text.capitalize()
    elif r < 0.45:
        text = text.title()
    text += rng.choice(["", "", "", ".", "!", "?", " ."])
    if rng.random() < 0.05:
        text = " " + text + " "
    return text


def _fill(pattern: str, voc: Vocabulary, goal: ObjectDesc, rng: random.Random) -> tuple[str, list[str]] | None:
    """Fill a noun-phrase pattern for ``goal``; returns the text and the attribute values it names."""
    has_material = goal.material is not None
    if "{m}" in pattern and not has_material:
        return None
    named = []
    slots = {"d": rng.choice(CORPUS_DETERMINERS), "n": rng.choice(GENERIC_NOUNS)}
    if "{c}" in pattern:
        slots["c"] = _colour_word(goal.colour, rng)
        named.append(goal.colour)
    if "{m}" in pattern:
        slots["m"] = goal.value("material")
        named.append(goal.value("material"))
    if "{t}" in pattern:
        slots["t"] = goal.type
        named.append(goal.type)
    return pattern.format(**slots), named


def _referring(
    voc: Vocabulary, rng: random.Random, wrappers: list[str], nps: dict, verbs: list[str], n: int
) -> list[Example]:
    out: list[Example] = []
    families = list(nps)
    while len(out) < n:
        family = rng.choice(families)
        goal = voc.goals[rng.randrange(len(voc.goals))]
        filled = _fill(rng.choice(nps[family]), voc, goal, rng)
        if filled is None:
            continue
        np_text, named = filled
        wrapper = rng.choice(wrappers)
        verb = rng.choice(verbs)
        if "{verb}" in wrapper and verb == "pick up" and rng.random() < 0.3:
            text = wrapper.replace("{verb} {np}", "pick {np} up").format(np=np_text)
        else:
            text = wrapper.format(verb=verb, np=np_text)
        out.append(Example(noise(text, rng), str(_conj(voc, named)), family))
    return out


def _answers(
    voc: Vocabulary, rng: random.Random, patterns: list[str], none_patterns: list[str], n: int
) -> list[Example]:
    out: list[Example] = []
    values = [(c.name, v) for c in voc.classes for v in c.values]
    while len(out) < n:
        if rng.random() < 0.12:
            out.append(Example(noise(rng.choice(none_patterns), rng), NO_PREFERENCE, "answer"))
            continue
        cls, value = values[rng.randrange(len(values))]
        word = _colour_word(value, rng) if cls == "colour" else value
        out.append(Example(noise(rng.choice(patterns).format(v=word), rng), voc.token_of(value), "answer"))
    return out


def _disjunctions(voc: Vocabulary, rng: random.Random, patterns: list[str], n: int) -> list[Example]:
    out: list[Example] = []
    colours = voc.attribute_class("colour").values
    types = voc.attribute_class("type").values
    while len(out) < n:
        c1, c2 = rng.sample(list(colours), 2)
        t = rng.choice(types)
        pattern = rng.choice(patterns)
        text = pattern.format(d=rng.choice(CORPUS_DETERMINERS), c1=_colour_word(c1, rng), c2=_colour_word(c2, rng), t=t)
        either: Expr = Or((_tok(voc, c1), _tok(voc, c2)))
        expr = canonical(And((either, _tok(voc, t))) if "{t}" in pattern else either, voc)
        out.append(Example(noise(text, rng), str(expr), "disjunction"))
    return out


def _negations(voc: Vocabulary, rng: random.Random, patterns: list[str], n: int) -> list[Example]:
    out: list[Example] = []
    colours = voc.attribute_class("colour").values
    types = voc.attribute_class("type").values
    while len(out) < n:
        pattern = rng.choice(patterns)
        c, t = rng.choice(colours), rng.choice(types)
        text = pattern.format(d=rng.choice(CORPUS_DETERMINERS), c=_colour_word(c, rng), t=t)
        if "{t}" in pattern and "{c}" in pattern:
            expr: Expr = And((_tok(voc, t), Not(_tok(voc, c))))
        elif "{t}" in pattern:
            expr = Not(_tok(voc, t))
        else:
            expr = Not(_tok(voc, c))
        out.append(Example(noise(text, rng), str(canonical(expr, voc)), "negation"))
    return out


def build_corpus(
    voc: Vocabulary, seed: int, n_train: int = 40_000, n_held_out: int = 4_000
) -> tuple[list[Example], list[Example]]:
    """(train, held-out) examples. The held-out set uses only templates that training never sees."""
    rng = random.Random(seed)
    share = {"referring": 0.55, "answer": 0.25, "disjunction": 0.1, "negation": 0.1}

    def make(n: int, held_out: bool) -> list[Example]:
        if held_out:
            wrappers, nps, verbs = WRAPPERS_HELD_OUT, NP_HELD_OUT, HELD_OUT_VERBS + VERBS
            ref = _referring(voc, rng, wrappers, nps, verbs, int(n * share["referring"] / 2))
            ref += _referring(voc, rng, wrappers, NP_TRAIN, verbs, int(n * share["referring"] / 4))
            ref += _referring(voc, rng, WRAPPERS_TRAIN, nps, VERBS, int(n * share["referring"] / 4))
            ans = _answers(voc, rng, ANSWERS_HELD_OUT, NO_PREFERENCE_HELD_OUT, int(n * share["answer"]))
            dis = _disjunctions(voc, rng, DISJUNCTION_HELD_OUT, int(n * share["disjunction"]))
            neg = _negations(voc, rng, NEGATION_HELD_OUT, int(n * share["negation"]))
        else:
            ref = _referring(voc, rng, WRAPPERS_TRAIN, NP_TRAIN, VERBS, int(n * share["referring"]))
            ans = _answers(voc, rng, ANSWERS_TRAIN, NO_PREFERENCE_TRAIN, int(n * share["answer"]))
            dis = _disjunctions(voc, rng, DISJUNCTION_TRAIN, int(n * share["disjunction"]))
            neg = _negations(voc, rng, NEGATION_TRAIN, int(n * share["negation"]))
        data = ref + ans + dis + neg
        rng.shuffle(data)
        return data

    return make(n_train, False), make(n_held_out, True)
