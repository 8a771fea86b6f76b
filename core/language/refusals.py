"""What the reader refuses by name rather than misreads: relations and places it cannot see, the history of an
object, several objects at once, verbs other than fetching, and unknown words in the place of the object."""

from __future__ import annotations

import re
from functools import cached_property

from robotask.core.kinds import ErrorKind, WordKind
from robotask.core.language.lexicon import edit_cost, zipf
from robotask.core.language.normalise import Normaliser
from robotask.core.language.reading import Reading, Word
from robotask.core.language.vocabulary import (
    DETERMINERS,
    EVERYTHING,
    EXCEPTIONS,
    FETCH_VERBS,
    HEADS,
    HISTORY,
    NEGATORS,
    RELATIONS,
    SEQUENCE,
    VERB_OPENERS,
    VERBS,
)

MIN_ZIPF = 2.5
"""The least English word frequency (wordfreq's Zipf scale) at which an unknown word counts as harmless."""
CHOOSING = (
    r"(?:like|likes|want|wants|prefer|choose|fancy|pick|see|find|spot|can|could|will|would|may|might|think|"
    r"reckon|mean|have|need|get|grab|bring|fetch|mind|care|please|are|am|is|do|feel|wish|say|said|"
    r"asked|requested|wanted|meant|ordered|guess|suppose|believe|hope|expect|imagine|bet|know|must|should)"
)
"""Verbs after "the ball you ..." that choose the object rather than tell its history."""
CLOSING = re.compile(
    r"\b(?:(?:that|this)\s+(?:is|will\s+be|would\s+be)\s+(?:everything|all|it)|(?:we|i)\s+(?:are|am)\s+"
    r"(?:done|finished|all\s+set)|all\s+done|nothing\s+(?:else|more))\b"
)
"""Words that end a conversation ("that's everything", "nothing else"): with no attribute word, no request."""


def _superlative(word: str) -> bool:
    """Whether ``word`` is the superlative of an English word ("lightest", "shiniest", "biggest", "nicest")."""
    if len(word) < 6 or not word.endswith("est"):
        return False
    stem = word[:-3]
    bases = [stem, stem + "e"]
    if stem.endswith("i"):
        bases.append(stem[:-1] + "y")
    if len(stem) > 2 and stem[-1] == stem[-2]:
        bases.append(stem[:-1])
    return any(zipf(b) >= 3.0 for b in bases)


def for_someone(classified: list[Word], i: int) -> bool:
    """Whether the noun at ``i`` follows "for" and a possessive ("the red key for my mum", "the box for your
    sister"): whom the object is for, not which object."""
    return (
        i >= 2
        and classified[i - 1].text in ("my", "your", "his", "her", "our", "their")
        and classified[i - 2].text == "for"
    )


def _harmless_use(words: list[str], i: int) -> bool:
    """Relation words in uses that are not relations: "right now", "that's right", "all right", "the other one"
    handled elsewhere."""
    w = words[i]
    nxt = words[i + 1] if i + 1 < len(words) else ""
    prev = words[i - 1] if i else ""
    if w == "right" and (nxt in ("now", "away") or prev in ("all", "is", "alright")):
        return True
    if w == "away" and prev == "right":
        return True
    if w == "other" and nxt == "than":
        return True
    return False


class Refusals(Normaliser):
    """What the reader refuses rather than misreads: relations, history, several objects, other verbs, and
    unknown words that name the object."""

    @cached_property
    def _event(self) -> re.Pattern:
        """A noun followed by a clause of what happened to it: "the ball you dropped", "the key we talked about",
        "the box that was moved" (not "the ball you like", "any key you can find": a choice, not a history)."""
        nouns = "|".join(
            sorted(
                {f for f, (cls, _) in self.forms.items() if cls == "type"} | HEADS - EVERYTHING, key=len, reverse=True
            )
        )
        return re.compile(
            rf"\b(?:{nouns})\s+(?:(?:that|which)\s+)?(?:(?:i|you|we|he|she|they)\s+(?!{CHOOSING}\b)"
            rf"|(?:that|which)\s+(?:was|were|got|had\s+been|has\s+been)\s+)(?P<verb>[a-z]+)"
        )

    def _unsupported(self, words: list[str]) -> Reading | None:
        bare = [w for w in words if w.isalpha()]
        joined = " ".join(bare)
        for kind, vocabulary in ((ErrorKind.UNSUPPORTED_RELATION, RELATIONS), (ErrorKind.UNSUPPORTED_HISTORY, HISTORY)):
            hits = [w for w in bare if w in vocabulary]
            if kind == ErrorKind.UNSUPPORTED_RELATION:
                hits = [w for i, w in enumerate(bare) if w in vocabulary and not _harmless_use(bare, i)]
                if (
                    words[:1] == ["right"]
                    and words[1:2]
                    and (
                        words[1] in ",;.!"
                        or words[1:3] in (["then", ","], ["so", ","])
                        or words[1] in ("ok", "okay", "well")
                    )
                ):
                    # "right, the grey key", "right then, the blue ball": an interjection
                    hits = hits[1:]
            if hits:
                return Reading(error_kind=kind, words=hits)
        if re.search(r"\b(last time|as before|same as)\b", joined):
            return Reading(error_kind=ErrorKind.UNSUPPORTED_HISTORY, words=["last time"])
        if re.search(r"\bone\s+more\b", joined):  # "one more key": another, after one already fetched
            return Reading(error_kind=ErrorKind.UNSUPPORTED_HISTORY, words=["one more"])
        if re.fullmatch(
            r"(?:oh\s+|ah\s+)?(?:never\s*mind|forget\s+(?:it|that)|cancel(?:\s+that)?)(?:\s+then)?", joined
        ):
            return Reading(error_kind=ErrorKind.NOT_AN_INSTRUCTION)  # "never mind": nothing to fetch, not "any"
        event = self._event.search(" ".join(words))
        if event is not None:  # "the ball you dropped", "the box that was moved": which object, by what happened
            return Reading(error_kind=ErrorKind.UNSUPPORTED_HISTORY, words=[event.group("verb")])
        if re.match(r"(?:what|where|why|how|who)\s+(?:is|are|was|were|do|does|did|many|much|colou?r)\b", joined):
            return Reading(error_kind=ErrorKind.NOT_AN_INSTRUCTION)  # "where is the key?": a question, not a request
        verbs = [w for w in bare if w in VERBS and w not in self.forms]
        if verbs:
            return Reading(error_kind=ErrorKind.UNSUPPORTED_VERB, words=verbs)
        return None

    def _unknown_use(self, classified: list[Word]) -> Reading | None:
        """An unknown word whose place says what it does, never read past: a verb ("squeeze the ball", "could you
        wipe the red key"), a comparison ("the key lighter than the box"), a superlative ("the oldest box", "the
        lightest of the boxes") or what is picked out of the phrase after "of" ("the handle of the box")."""
        for i, c in enumerate(classified):
            if c.kind is not WordKind.UNKNOWN or zipf(c.text) < MIN_ZIPF:
                continue  # a rare or invented word is named as unknown wherever it stands
            before = classified[i - 1] if i else None
            after = classified[i + 1] if i + 1 < len(classified) else None
            if after is not None and after.text == "than":
                return Reading(error_kind=ErrorKind.UNSUPPORTED_RELATION, words=[c.text])
            if before is not None and before.text in ("the", "your", "my") and _superlative(c.text):
                return Reading(error_kind=ErrorKind.UNSUPPORTED_RELATION, words=[c.text])
            opens = (
                before is None
                or (before.kind is WordKind.SEPARATOR and before.text in ",;.!?")
                or before.text in VERB_OPENERS
            )
            names = after is not None and (
                after.kind is WordKind.ATTRIBUTE
                or (after.text in DETERMINERS and after.text != "of")
                or after.text in ("it", "them", "me", "us")
            )
            fetch_typo = any(edit_cost(c.text, v) is not None for v in FETCH_VERBS)  # "lit the key": lift, typed
            if opens and names and not c.text.endswith("ly") and not fetch_typo:
                return Reading(error_kind=ErrorKind.UNSUPPORTED_VERB, words=[c.text])
            if (
                before is not None
                and before.text in DETERMINERS
                and after is not None
                and after.text == "of"
                and i + 2 < len(classified)
                and (classified[i + 2].text in DETERMINERS or classified[i + 2].kind is WordKind.ATTRIBUTE)
            ):
                return Reading(error_kind=ErrorKind.UNKNOWN_WORD, words=[c.text])  # "the handle of the box"
        return None

    def _several(self, words: list[str]) -> Reading | None:
        """Two objects or a sequence: "the ball and the key", "first X then Y", "both", "all the keys"."""
        bare = [w for w in words if w.isalpha()]
        seq = [w for i, w in enumerate(bare) if w in SEQUENCE and w not in ("then", "all")]
        seq += [
            w
            for i, w in enumerate(bare)
            if w == "after" and i + 1 < len(bare) and bare[i + 1] in ("that", "this", "it", "which")
        ]
        seq += [
            w
            for i, w in enumerate(bare)
            if w == "all"
            and i + 1 < len(bare)
            and (bare[i + 1] in DETERMINERS or bare[i + 1] in self.forms or bare[i + 1] in HEADS)
        ]
        if self._two_heads(bare):
            seq.append("then")
        if seq:
            return Reading(error_kind=ErrorKind.TWO_OBJECTS, words=seq)
        if self._two_heads(bare, conjunction=True):
            return Reading(error_kind=ErrorKind.TWO_OBJECTS, words=["and"])
        return None

    def _two_heads(self, bare: list[str], conjunction: bool = False) -> bool:
        """Whether "and" (or "then") joins two noun phrases that each have a head of their own."""
        joins = [i for i, w in enumerate(bare) if w in (("and", "plus") if conjunction else ("then",))]
        for i in joins:
            left, right = bare[:i], bare[i + 1 :]

            def head(ws: list[str]) -> bool:
                return any(w in HEADS - EVERYTHING or self.forms.get(w, ("", ""))[0] == "type" for w in ws)

            def named(ws: list[str]) -> bool:  # the second phrase must name something of its own
                return any(w in self.forms for w in ws)

            negated = (
                any(w in NEGATORS or w in ("or", "either") for w in left[-2:])
                or any(w in NEGATORS for w in right[:2])
                or self._excepted(left)
            )
            if head(left) and head(right) and named(right) and not negated:
                return True
        return False

    def _excepted(self, left: list[str]) -> bool:
        """Whether the words before an "and" are a list of exceptions still open ("anything except the ball and
        ..."): an exception word, and after it no separator that closes it."""
        for w in reversed(left):
            if w in EXCEPTIONS:
                return True
            if w in ("but", "so", "then"):
                return False
        return False
