"""Which words of an input the world does not know: they are named in the rejection, never guessed at."""

from __future__ import annotations

import re
from functools import cached_property, lru_cache

from robotask.core.attributes import WORLDS, Vocabulary
from robotask.core.language import compositional
from robotask.core.language.corpus import (
    ANSWERS_HELD_OUT,
    ANSWERS_TRAIN,
    DISJUNCTION_HELD_OUT,
    DISJUNCTION_TRAIN,
    HELD_OUT_VERBS,
    NEGATION_HELD_OUT,
    NEGATION_TRAIN,
    NO_PREFERENCE_HELD_OUT,
    NO_PREFERENCE_TRAIN,
    NP_HELD_OUT,
    NP_TRAIN,
    VERBS,
    WRAPPERS_HELD_OUT,
    WRAPPERS_TRAIN,
    _words,
)
from robotask.core.language.vocabulary import (
    CORPUS_DETERMINERS,
    EXTRA_WORDS,
    FOREIGN_ATTRIBUTE_WORDS,
    GENERIC_NOUNS,
    OPERATOR_WORDS,
    TEMPLATE_HEADS,
    TEMPLATE_PLURAL_HEADS,
    word_forms,
)


def lexicon(voc: Vocabulary) -> set[str]:
    """Every word the corpus of ``voc`` can contain (before typos)."""
    words = _words(
        VERBS,
        HELD_OUT_VERBS,
        GENERIC_NOUNS,
        CORPUS_DETERMINERS,
        WRAPPERS_TRAIN,
        WRAPPERS_HELD_OUT,
        NP_TRAIN,
        NP_HELD_OUT,
        ANSWERS_TRAIN,
        ANSWERS_HELD_OUT,
        NO_PREFERENCE_TRAIN,
        NO_PREFERENCE_HELD_OUT,
        DISJUNCTION_TRAIN,
        DISJUNCTION_HELD_OUT,
        NEGATION_TRAIN,
        NEGATION_HELD_OUT,
        EXTRA_WORDS,
        compositional.WORDS,
        TEMPLATE_HEADS,
        TEMPLATE_PLURAL_HEADS,
    )
    for cls in voc.classes:
        words.update(cls.values)
    if "grey" in words:
        words.add("gray")
    else:
        words.discard("gray")
    return words


WORD = re.compile(r"[a-z]+(?:'[a-z]+)?")


@lru_cache(maxsize=4096)
def zipf(word: str) -> float:
    """How common ``word`` is in English (``wordfreq``'s Zipf scale: 0 unknown, about 7 for "the")."""
    from wordfreq import zipf_frequency

    return zipf_frequency(word, "en")


def edit_cost(a: str, b: str) -> float | None:
    """The cost of the one edit that turns ``a`` into ``b`` (swap of neighbours 0.8, a dropped or doubled letter 0.9,
    a wrong letter 1.0; 0 when equal), or None when more than one edit is needed.

    >>> edit_cost("rde", "red"), edit_cost("gren", "green"), edit_cost("gren", "grey"), edit_cost("orange", "green")
    (0.8, 0.9, 1.0, None)
    """
    if a == b:
        return 0.0
    la, lb = len(a), len(b)
    if abs(la - lb) > 1:
        return None
    if la == lb:
        diff = [i for i in range(la) if a[i] != b[i]]
        if len(diff) == 1:
            return 1.0
        if len(diff) == 2 and diff[1] == diff[0] + 1 and a[diff[0]] == b[diff[1]] and a[diff[1]] == b[diff[0]]:
            return 0.8
        return None
    short, long_ = (a, b) if la < lb else (b, a)
    i = 0
    while i < len(short) and short[i] == long_[i]:
        i += 1
    return 0.9 if short[i:] == long_[i + 1 :] else None


def edit_distance(a: str, b: str) -> int:
    """The least number of inserted, dropped, wrong or swapped neighbouring letters that turn ``a`` into ``b``.

    >>> edit_distance("metle", "metal"), edit_distance("rde", "red"), edit_distance("box", "box")
    (2, 1, 0)
    """
    prev2: list[int] = []
    prev = list(range(len(b) + 1))
    for i in range(1, len(a) + 1):
        row = [i] + [0] * len(b)
        for j in range(1, len(b) + 1):
            row[j] = min(prev[j] + 1, row[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1]))
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                row[j] = min(row[j], prev2[j - 2] + 1)
        prev2, prev = prev, row
    return prev[-1]


def within_one_edit(a: str, b: str) -> bool:
    """Whether ``a`` becomes ``b`` by at most one insertion, deletion, substitution or swap of neighbours.

    >>> within_one_edit("bleu", "blue"), within_one_edit("rde", "red"), within_one_edit("orange", "green")
    (True, True, False)
    """
    return edit_cost(a, b) is not None


class WordChecker:
    """Known words are the corpus lexicon; a word one edit away from a known word is a typo of it, unless it is an
    attribute word of the wider world ("pink" is not a typo of "pick")."""

    def __init__(self, voc: Vocabulary) -> None:
        self.voc = voc
        self.known = lexicon(voc) | set(word_forms(voc))  # the corpus' words and every form the reader knows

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
        """Each word form that names an attribute value (the reader's: plurals of types, 'gray', 'metallic', ...) ->
        its base-task token."""
        return {form: self.voc.token_of(value) for form, (_, value) in word_forms(self.voc).items()}

    def named_tokens(self, text: str) -> set[str]:
        """The base-task tokens whose attribute words ``text`` names, one-character typos included: what an
        expression of ``text`` may contain."""
        return self.named(text)[0]

    def named_groups(self, text: str) -> list[frozenset[str]]:
        """What an expression of ``text`` must account for: per attribute word, the tokens it may name. A word of
        the lexicon names its own token; a typo names each token it is one edit from ("gren": green or grey). A
        word that may as well be a typo of another known word ("ned": need or red) is left out."""
        return self.named(text)[1]

    def named(self, text: str) -> tuple[set[str], list[frozenset[str]]]:
        """:meth:`named_tokens` and :meth:`named_groups` of ``text``, from one reading of its words."""
        words = self._attribute_words(text)
        return {token for _, tokens in words for token in tokens}, [tokens for required, tokens in words if required]

    def _attribute_words(self, text: str) -> list[tuple[bool, frozenset[str]]]:
        """Per word of ``text`` that names attribute values (typos included): whether it must be accounted for
        (see :meth:`named_groups`) and the tokens it may name."""
        out = []
        for word in dict.fromkeys(WORD.findall(text.lower())):
            if word in self._forms:
                out.append((True, frozenset({self._forms[word]})))
            elif word not in self.known:  # a word of the lexicon is itself, not a typo ("grab" is no "gray")
                tokens = frozenset(t for form, t in self._forms.items() if within_one_edit(word, form))
                if tokens:
                    out.append((not any(within_one_edit(word, k) for k in self._plain), tokens))
        return out

    @cached_property
    def _plain(self) -> set[str]:
        """The known words that name no attribute value."""
        return {k for k in self.known if k not in self._forms and len(k) >= 3}

    def operators(self, text: str) -> set[str]:
        """The operators beside AND that ``text`` has a word for: NOT ("not", "but", "except", "other than",
        "isn't", "isnt", ...) and OR ("or", "either", "else"); a word of four letters or more counts with a typo."""
        out = set()
        for word in WORD.findall(text.lower()):
            if word.endswith("n't") or (word.endswith("nt") and word[:-2] + "n't" in self.known):  # "isnt"
                out.add("NOT")
            for op, cues in OPERATOR_WORDS.items():
                if word in cues or (word not in self.known and self._typo_of_cue(word, cues)):
                    out.add(op)
        return out

    def _typo_of_cue(self, word: str, cues: set[str]) -> bool:
        """A typo of a cue word of four letters or more, unless it may as well be a typo of another known word
        ("thank": "thanks" or "than")."""
        return any(len(c) >= 4 and within_one_edit(word, c) for c in cues) and not any(
            within_one_edit(word, k) for k in self._plain - self._cues
        )

    @cached_property
    def _cues(self) -> set[str]:
        return set().union(*OPERATOR_WORDS.values())

    def message(self, unknown: list[str]) -> str:
        listed = ", ".join(f"'{w}'" for w in unknown)
        hints = []
        for cls in self.voc.classes:
            values = list(cls.values)
            hints.append(f"{cls.name}s: {', '.join(values)}")
        noun = "word" if len(unknown) == 1 else "words"
        return f"I don't know the {noun} {listed}. This world has {'; '.join(hints)}.{self._elsewhere(unknown)}"

    def _elsewhere(self, unknown: list[str]) -> str:
        """A hint where an unknown word names an attribute value of another world ("metal" in the two-attribute
        world)."""
        for world, voc in WORLDS.items():
            if voc.world == self.voc.world:
                continue
            forms = word_forms(voc)
            named = [w for w in unknown if w in forms]
            if named:
                return f" ('{named[0]}' is a word of the {world}-attribute world: add --world {world}.)"
        return ""
