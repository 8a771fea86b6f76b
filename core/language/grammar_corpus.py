"""Examples of the grammar's families for the translator's training and held-out measures: requests drawn from
the families' templates (:mod:`robotask.core.language.compositional`), worded like the template corpus, and kept
only where the decoder's rules admit their target."""

from __future__ import annotations

import random
from typing import Any

from robotask.core.attributes import Vocabulary
from robotask.core.expr import canonical
from robotask.core.language.compositional import FAMILIES, Phrases, family_example, wrapped
from robotask.core.language.corpus import Example, noise
from robotask.core.language.lexicon import WordChecker
from robotask.core.language.symbols import MAX_OUTPUT, target_symbols


def grammar_examples(voc: Vocabulary, seed: int, n: int, held_out: bool = False) -> list[Example]:
    """``n`` requests of the grammar's families, spread evenly over them, from their held-out or training
    templates; typos, casing and punctuation as in the template corpus."""
    rng = random.Random(seed)
    phrases = Phrases(voc, rng)
    checker = WordChecker(voc)
    families = list(FAMILIES)
    out: list[Example] = []
    while len(out) < n:
        family = families[len(out) % len(families)]
        templates = FAMILIES[family].held_out if held_out else FAMILIES[family].train
        made = family_example(family, rng.choice(templates), phrases, voc)
        if made is None:
            continue
        text, expr = made
        target = str(canonical(expr, voc))
        text = noise(wrapped(text, family, rng, held_out), rng)
        if len(target_symbols(target)) >= MAX_OUTPUT or not decodable(checker, text, target):
            continue  # a typo that hides a cue word ("nthing"): no decoder could write the target
        out.append(Example(text, target, family))
    return out


def decodable(checker: Any, text: str, target: str) -> bool:
    """Whether the decoder's rules for ``text`` admit ``target``: only tokens the text names, every attribute word
    accounted for, NOT and OR only where a word asks for them."""
    symbols = target.replace("(", " ").replace(")", " ").split()
    tokens = {s for s in symbols if s.startswith("pickup_")}
    named, groups = checker.named(text)
    return (
        tokens <= named
        and all(group & tokens for group in groups)
        and {s for s in symbols if s in ("NOT", "OR")} <= checker.operators(text)
    )
