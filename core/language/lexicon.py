"""Which words of an input the world does not know: they are named in the rejection, never guessed at."""

from __future__ import annotations

import re
from functools import cached_property

from robotask.core.attributes import Vocabulary
from robotask.core.language.corpus import FOREIGN_ATTRIBUTE_WORDS, lexicon

WORD = re.compile(r"[a-z]+(?:'[a-z]+)?")


def within_one_edit(a: str, b: str) -> bool:
    """Whether ``a`` becomes ``b`` by at most one insertion, deletion, substitution or swap of neighbours.

    >>> within_one_edit("bleu", "blue"), within_one_edit("rde", "red"), within_one_edit("orange", "green")
    (True, True, False)
    """
    if a == b:
        return True
    la, lb = len(a), len(b)
    if abs(la - lb) > 1:
        return False
    if la == lb:
        diff = [i for i in range(la) if a[i] != b[i]]
        if len(diff) == 1:
            return True
        return len(diff) == 2 and diff[1] == diff[0] + 1 and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]]
    if la > lb:
        a, b = b, a
    i = 0
    while i < len(a) and a[i] == b[i]:
        i += 1
    return a[i:] == b[i + 1:]


class WordChecker:
    """Known words are the corpus lexicon; a word one edit away from a known word is a typo of it, unless it is an
    attribute word of the wider world ("pink" is not a typo of "pick")."""

    def __init__(self, voc: Vocabulary) -> None:
        self.voc = voc
        self.known = lexicon(voc)

    @cached_property
    def foreign(self) -> set[str]:
        return FOREIGN_ATTRIBUTE_WORDS - self.known

    def unknown(self, text: str) -> list[str]:
        """The words of ``text`` that name nothing this world knows, in order, without repeats."""
        out: list[str] = []
        for word in WORD.findall(text.lower()):
            if word in self.known or word in out:
                continue
            if word in self.foreign or not any(within_one_edit(word, k) for k in self.known if len(k) >= 3):
                out.append(word)
        return out

    @cached_property
    def _forms(self) -> dict[str, str]:
        """Each word form that names an attribute value (plurals of types, 'gray') -> its base-task token."""
        forms = {}
        for cls in self.voc.classes:
            for value in cls.values:
                token = self.voc.token_of(value)
                forms[value] = token
                if cls.name == "type":
                    forms[value + "s"] = forms[value + "es"] = token
        if "grey" in forms:
            forms["gray"] = forms["grey"]
        return forms

    def named_tokens(self, text: str) -> set[str]:
        """The base-task tokens whose attribute words ``text`` names, one-character typos included: what an
        expression of ``text`` may contain."""
        out = set()
        for word in set(WORD.findall(text.lower())):
            if word in self.known and word not in self._forms:
                continue  # a word of the lexicon is itself, not a typo ("grab" is no "gray")
            out.update(token for form, token in self._forms.items() if within_one_edit(word, form))
        return out

    def message(self, unknown: list[str]) -> str:
        listed = ", ".join(f"'{w}'" for w in unknown)
        hints = []
        for cls in self.voc.classes:
            values = list(cls.values)
            hints.append(f"{cls.name}s: {', '.join(values)}")
        noun = "word" if len(unknown) == 1 else "words"
        return f"I don't know the {noun} {listed}. This world has {'; '.join(hints)}."
