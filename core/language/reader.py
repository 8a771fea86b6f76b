"""A second, rule-based reading of a request: the meaning of the operators in everyday speech.

The T5 translator learns the corpus's phrasings; this reader knows what "or", "not", "no", "don't want", "except",
"other than", "neither ... nor" and "one" do to the noun phrases around them, whatever the words between. It also
says what the robot cannot do (relations, history, two objects, other verbs) instead of dropping it, and which
words are harmless English (a maintained word list, ``wordfreq``) rather than unknown. An unknown ordinary word
that leaves the object named ("the green ball this time", "the shiny key") is left out and the reading read back
naming it; one that names the object ("the red chair") is refused, as is one whose place says what it does (a verb
before the object, "squeeze the ball"; a comparison or superlative, "the lightest of the boxes"). A self-correction
("the ball, sorry, the box") replaces what it corrects.

The translator acts when both readings agree; when they differ, or only one of them has a reading, it reads the
request back for confirmation (see :meth:`robotask.core.language.model.Translator.translate_many`).

Grammar, informally: a request is groups joined by AND (commas, "and", "but"); a group is an optional negation
and a disjunction of noun phrases ("or"); a noun phrase is attribute words (a "non-" one negated) and a head
("ball", "one", "thing"), a relative clause ("that is red") included.
"one" takes the type of the noun phrase before it ("the red ball or the blue one"), and attribute words without a
head take the type of the noun phrase that follows ("a red or blue key").

The reader is three layers, each a module: :mod:`.normalise` (the words as the parser reads them: contractions, set
phrases, spelling), :mod:`.refusals` (what it refuses by name) and this one (each word's kind, and the parse); the
words themselves are data in :mod:`.vocabulary`, and what a reading is in :mod:`.reading`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from robotask.core.expr import And, Expr, Not, Or, Token, canonical
from robotask.core.kinds import ErrorKind, WordKind
from robotask.core.language.lexicon import zipf
from robotask.core.language.normalise import REPAIR, contracted
from robotask.core.language.reading import Reading, Word
from robotask.core.language.refusals import CLOSING, MIN_ZIPF, Refusals, for_someone
from robotask.core.language.vocabulary import (
    DEGREES,
    DETERMINERS,
    EVERYTHING,
    EXCEPTIONS,
    FETCH,
    FUNCTION_WORDS,
    HEADS,
    NEGATORS,
    NO_PREFERENCE,
    TRAILERS,
)

NEGATED = "not "
"""A phrase's key prefix for the values its "non-" words exclude ("non-red": "not colour" -> {red})."""


@dataclass
class _Groups:
    """The reader's parse so far: groups joined by AND, each (negated, phrases, heads), and the phrase being read.
    A head is the word that ended a phrase ("ball" as "type", "one", "thing") or False."""

    groups: list[tuple[bool, list[dict[str, set[str]]], list[str | bool]]] = field(default_factory=list)
    negated: bool = False
    phrases: list[dict[str, set[str]]] = field(default_factory=lambda: [{}])
    heads: list[str | bool] = field(default_factory=lambda: [False])
    operators: bool = False
    """An operator word was read (NOT, OR, non-)."""
    previous_everything: bool = False
    repaired_type: set[str] | None = None
    """The type of the phrases a self-correction replaced ("the red ball, sorry, the blue one": a ball)."""
    exception: str = ""
    """The negation word of the group ("except", "not", ...)."""

    def close(self) -> None:
        """End the group being read."""
        kept = [(p, h) for p, h in zip(self.phrases, self.heads) if p or h]
        if kept:
            self.groups.append((self.negated, [p for p, _ in kept], [h for _, h in kept]))
        self.negated, self.phrases, self.heads = False, [{}], [False]

    def alternative(self) -> None:
        """Start another phrase of the group's disjunction."""
        self.phrases.append({})
        self.heads.append(False)
        self.operators = True


class Reader(Refusals):
    """Reads requests of one world: the words normalised and mended (:class:`~.normalise.Normaliser`), what it cannot
    do refused by name (:class:`~.refusals.Refusals`), the rest parsed into an expression."""

    def classify(self, word: str) -> Word:
        """What one word is (a typo taken for the word it is one of)."""
        if word in ",;.!?":
            return Word(WordKind.SEPARATOR, word)
        if word == REPAIR:
            return Word(WordKind.REPAIR, word)
        if word in self.foreign:  # an attribute word of the wider world: never a typo of a known word
            return Word(WordKind.UNKNOWN, word)
        if word in self.forms:
            cls, value = self.forms[word]
            return Word(WordKind.ATTRIBUTE, word, cls, value)
        if word in HEADS:
            return Word(WordKind.HEAD, word)
        if word in ("or", "either", "else", "otherwise"):
            return Word(WordKind.OR, word)
        if word == "non":
            return Word(WordKind.NON, word)
        if word == "likewise":
            return Word(WordKind.LIKEWISE, word)
        if word in NEGATORS:
            return Word(WordKind.NOT, word)
        if word in ("and", "but", "while", "with"):
            return Word(WordKind.SEPARATOR, word)
        if (
            word in self.known
            or word in FETCH
            or word in TRAILERS
            or word in EVERYTHING
            or word in NO_PREFERENCE
            or word in FUNCTION_WORDS
        ):
            return Word(WordKind.IGNORE, word)
        typo = self._typo(word)
        if typo is not None:
            cls, value = self.forms[typo]
            return Word(WordKind.ATTRIBUTE, word, cls, value)
        if self._typo_of_known(word):
            return Word(WordKind.IGNORE, word)
        return Word(WordKind.UNKNOWN, word)

    # --- reading ----------------------------------------------------------------------------------------------

    def read(self, text: str, _guess: bool = False) -> Reading:
        expanded = contracted(text)
        words = self._words(expanded)
        if not any(c.isalpha() for c in text):
            return Reading(error_kind=ErrorKind.NOT_AN_INSTRUCTION)
        found = self._several(words) or self._unsupported(words)
        if found is not None:
            return found
        if CLOSING.search(expanded) and not any(w in self.forms for w in words):
            return Reading(error_kind=ErrorKind.NOT_AN_INSTRUCTION)  # "cheers, that's everything": the end, not "any"
        classified = [self.classify(w) for w in words]
        found = self._unknown_use(classified)
        if found is not None:
            return found
        unknown = [c.text for c in classified if c.kind is WordKind.UNKNOWN]
        content, skipped = self._content_words(classified)
        strange = [w for w in unknown if zipf(w) < MIN_ZIPF]
        if content or strange:
            unread = content or list(dict.fromkeys(strange))
            guessed = {w: self._clipped(w) or self._misspelt(w) for w in unread}
            if all(guessed.values()) and not _guess:
                reading = self.read(" ".join(guessed.get(w) or w for w in words), _guess=True)
                if reading.error_kind is None:
                    reading.guessed = {w: g for w, g in guessed.items() if g}
                    return reading
            return Reading(error_kind=ErrorKind.UNKNOWN_WORD, words=unread)
        items = [c for c in classified if c.kind not in (WordKind.IGNORE, WordKind.UNKNOWN)]
        if not any(c.kind in (WordKind.ATTRIBUTE, WordKind.HEAD) for c in items):
            bare = {w for w in words if w.isalpha()}
            if bare & {"neither", "none", "nor"}:
                return Reading(error_kind=ErrorKind.NONE_WANTED)
            if bare & NO_PREFERENCE and not skipped:
                return Reading(no_preference=True)
            if unknown:  # words, but none that names anything here: say which
                return Reading(error_kind=ErrorKind.UNKNOWN_WORD, words=list(dict.fromkeys(unknown)))
            return Reading(error_kind=ErrorKind.NOT_AN_INSTRUCTION)
        expr, operators = self._parse(items)
        if expr is None and skipped:  # the unknown words were all it said of the object ("the snorkel one")
            return Reading(error_kind=ErrorKind.UNKNOWN_WORD, words=skipped)
        if expr is None and operators and any(c.kind is WordKind.NOT for c in items):
            # "not that one", "anything but this one": an exception that names nothing here points at an earlier one
            pointed = [
                f"{w} {words[i + 1]}"
                for i, w in enumerate(words[:-1])
                if w in ("that", "this", "those", "these", "the") and words[i + 1] in HEADS
            ]
            if pointed:
                return Reading(error_kind=ErrorKind.UNSUPPORTED_HISTORY, words=pointed[:1])
        if expr is None:
            return Reading(no_preference=True)
        return Reading(expression=canonical(expr, self.voc), operators=operators, skipped=skipped)

    def _content_words(self, classified: list[Word]) -> tuple[list[str], list[str]]:
        """Unknown words in the place of a noun (after a determiner or an attribute, at the end of a phrase) or of
        an adjective (before the noun), as (refused, skipped).

        Refused: words that name something the world lacks: an attribute word of the wider world, or the noun of a
        phrase that has no noun of this world ("the red chair", "fetch the pen"). Skipped: ordinary words that
        leave the object named: the noun of a phrase of its own after a whole noun phrase, with no attribute word
        ("the green ball this time", "the box on the shelf"), or an adjective before a noun of this world ("the
        shiny key"); the reading without them (where it still names an attribute) is read back, never acted on at
        once."""
        refused, skipped = [], []
        for i, c in enumerate(classified):
            if c.kind is not WordKind.UNKNOWN:
                continue
            if c.text in self.foreign:
                refused.append(c.text)
                continue
            before = classified[i - 1] if i else None
            after = classified[i + 1] if i + 1 < len(classified) else None
            # after a determiner or an adjective ("the red chair"), not after the noun ("the red box asap")
            noun_place = before is not None and (
                (before.kind is WordKind.ATTRIBUTE and before.cls != "type")
                or before.text in DETERMINERS
                or before.text == "with"
            )  # "the ball with stripes"
            if (
                before is not None
                and before.text in DEGREES
                and (after is None or after.kind is WordKind.SEPARATOR)
                and not c.text.endswith("ly")
            ):  # "quite urgently": an adverb, said of the asking
                # "a key, not too heavy": said of the object, as an adjective after the noun (not "I'm not fussed")
                k = i - 1
                while k >= 0 and classified[k].text in DEGREES:
                    k -= 1
                noun_place = k >= 0 and (
                    classified[k].kind in (WordKind.SEPARATOR, WordKind.HEAD) or classified[k].cls == "type"
                )
            # the end of the request, or a separator straight after an adjective and the word ("a blue cup, please";
            # "my favourite, the red ball" names no object in "favourite")
            ends = (
                after is None
                or after.text in TRAILERS
                or after.text in (".", "!", "?")
                or (after.kind is WordKind.SEPARATOR and before is not None and before.kind is WordKind.ATTRIBUTE)
            )
            # a word between a determiner and the noun describes the object ("the shiny key", "an ugly red box")
            described = after is not None and (
                (after.kind is WordKind.HEAD and after.text not in EVERYTHING) or after.kind is WordKind.ATTRIBUTE
            )
            adjective_place = before is None or before.kind is WordKind.ATTRIBUTE or before.text in DETERMINERS
            clipped = self._clippings(c.text) > 0  # "bl": maybe an attribute word, clipped; never left out
            if noun_place and ends:
                if not self._after_whole_phrase(classified, i) or clipped:
                    refused.append(c.text)
                elif not for_someone(classified, i):  # "the green box for my dad": not which object, not asked
                    skipped.append(c.text)
            elif described and adjective_place:
                (refused if clipped else skipped).append(c.text)
        refused = list(dict.fromkeys(refused))
        return refused, [w for w in dict.fromkeys(skipped) if w not in refused]

    @staticmethod
    def _after_whole_phrase(classified: list[Word], i: int) -> bool:
        """Whether the unknown noun at ``i`` heads a phrase of its own (no attribute word in it) that follows a
        noun phrase with a noun of this world: "the blue key for the door", not "the red chair", "the box with
        the red lid" or "fetch the pen"."""
        for c in reversed(classified[:i]):
            if c.kind is WordKind.HEAD or (c.kind is WordKind.ATTRIBUTE and c.cls == "type"):
                return True
            if c.kind is WordKind.SEPARATOR and c.text in ",;":  # "the red ball, my friend"
                continue
            if c.kind in (
                WordKind.ATTRIBUTE,
                WordKind.SEPARATOR,
                WordKind.OR,
                WordKind.NOT,
                WordKind.NON,
                WordKind.UNKNOWN,
                WordKind.REPAIR,
            ):
                return False
        return False

    def _parse(self, items: list[Word]) -> tuple[Expr | None, bool]:
        """Groups joined by AND; each an optional NOT over a disjunction of noun phrases."""
        st = _Groups()
        for k, item in enumerate(items):
            if item.kind is WordKind.NON:  # "the non-red ball": the next attribute word is negated inside the phrase
                continue
            if item.kind is WordKind.LIKEWISE:  # "a red ball or key": the key is red too
                if len(st.phrases) > 1:
                    for cls, values in st.phrases[-2].items():
                        if cls != "type":
                            st.phrases[-1].setdefault(cls, set(values))
            elif item.kind is WordKind.ATTRIBUTE and k and items[k - 1].kind is WordKind.NON:
                assert item.cls is not None and item.value is not None  # an attribute word names both
                st.phrases[-1].setdefault(NEGATED + item.cls, set()).add(item.value)
                st.operators = True
            elif item.kind is WordKind.ATTRIBUTE:
                assert item.cls is not None and item.value is not None
                st.phrases[-1].setdefault(item.cls, set()).add(item.value)
                if item.cls == "type":
                    st.heads[-1] = st.heads[-1] or "type"
            elif item.kind is WordKind.HEAD:
                st.heads[-1] = st.heads[-1] or item.text
                st.previous_everything = item.text in EVERYTHING
            elif item.kind is WordKind.OR:
                if item.text != "either" and (st.phrases[-1] or st.heads[-1]):
                    st.alternative()
            elif item.kind is WordKind.NOT:
                if item.text == "no" and k + 1 < len(items) and items[k + 1].kind is WordKind.SEPARATOR:
                    continue  # "no, not the box": an interjection
                if st.phrases[-1] or st.heads[-1]:
                    st.close()
                st.negated, st.operators, st.exception = True, True, item.text
            elif item.kind is WordKind.SEPARATOR:
                self._separator(st, items, k)
            elif item.kind is WordKind.REPAIR and any(
                i.kind in (WordKind.ATTRIBUTE, WordKind.HEAD) for i in items[k + 1 :]
            ):
                st.close()
                said = [p["type"] for _, phrases, _ in st.groups for p in phrases if p.get("type")]
                st.repaired_type = set(said[-1]) if said else st.repaired_type
                st.groups, st.negated = [], False
        st.close()
        if not st.groups:
            return None, st.operators
        return self._meaning(st.groups, st.repaired_type), st.operators

    def _separator(self, st: _Groups, items: list[Word], k: int) -> None:
        """A separator (a comma, "but", "and", a full stop) usually ends a group; where the words go on it does not."""
        item = items[k]
        nxt = items[k + 1] if k + 1 < len(items) else None
        if k and items[k - 1].kind is WordKind.OR:
            return  # "or, failing that, a box": the disjunction goes on
        if item.text == "but" and st.previous_everything and not (st.phrases[-1] and any(st.phrases[-1].values())):
            st.close()  # "anything but a box": but = except
            st.negated, st.operators = True, True
            return
        if nxt is not None and nxt.kind is WordKind.OR and nxt.text != "either":
            return  # ", or maybe the key": the disjunction goes on ("; either ..." starts one)
        if item.text == "and" and st.negated and st.exception in EXCEPTIONS:
            st.close()  # "anything except keys and boxes": the exception goes on
            st.negated = True
            return
        if (
            item.text == ","
            and self._list_continues(items, k)
            and not st.negated
            and not ((st.heads[-1] or "type" in st.phrases[-1]) and self._attributes_follow(items, k))
        ):
            st.alternative()
            return
        st.close()

    @staticmethod
    def _attributes_follow(items: list[Word], k: int) -> bool:
        """After the comma at ``k``, only attribute words of no type and "or" ("any ball, red or green"): they
        describe the noun before the comma rather than name alternatives to it."""
        rest = [
            i
            for i in items[k + 1 :]
            if i.kind is not WordKind.IGNORE and not (i.kind is WordKind.SEPARATOR and i.text in ".!?")
        ]
        return bool(rest) and all(
            i.kind is WordKind.OR or (i.kind is WordKind.ATTRIBUTE and i.cls != "type") for i in rest
        )

    @staticmethod
    def _list_continues(items: list[Word], k: int) -> bool:
        """A comma inside a list of alternatives ("red, blue or green"): an "or" follows before any other
        separator, and no negation."""
        for item in items[k + 1 :]:
            if item.kind is WordKind.OR:
                return True
            if item.kind in (WordKind.SEPARATOR, WordKind.NOT):
                return False
        return False

    def _meaning(self, groups: list[Any], repaired_type: set[str] | None = None) -> Expr | None:
        """The expression of the groups, with "one" and headless phrases taking a type from their neighbours."""
        flat = [(gi, pi) for gi, (_, phrases, _) in enumerate(groups) for pi in range(len(phrases))]
        types: dict[tuple[int, int], set[str] | None] = {}
        for gi, pi in flat:
            types[gi, pi] = groups[gi][1][pi].get("type")
        # a phrase without a type takes the type of the phrase before it ("one") or, within a disjunction of
        # headless phrases, of the phrase after it ("a red or blue key")
        for n, (gi, pi) in enumerate(flat):
            phrase, has_head = groups[gi][1][pi], bool(groups[gi][2][pi])
            if "type" in phrase or not phrase:
                continue
            later = [f for f in flat[n + 1 :] if f[0] == gi and types[f]]
            earlier = [t for t in (types[f] for f in flat[:n]) if t]
            if not has_head and later:
                # "a red or a blue plastic key": the headless phrase shares the noun and what else it lacks
                for cls, values in groups[later[0][0]][1][later[0][1]].items():
                    if not cls.startswith(NEGATED) and not phrase.get(cls):
                        phrase[cls] = set(values)
            elif earlier and groups[gi][2][pi] in ("one", "ones"):  # "one" refers back; "thing" does not
                phrase["type"] = set(earlier[-1])
            elif repaired_type and groups[gi][2][pi] in ("one", "ones"):  # "the red ball, sorry, the blue one"
                phrase["type"] = set(repaired_type)
            elif not has_head and pi and groups[gi][2][pi - 1] == "type":
                # "a ball made of metal or plastic": a bare attribute after "or" takes the rest of the phrase before
                for cls, values in groups[gi][1][pi - 1].items():
                    phrase.setdefault(cls, set(values))
        parts: list[Expr] = []
        for negated, phrases, _ in groups:
            read = [self._phrase(p) for p in phrases]
            alts = [a for a in read if a is not None]
            if not alts:
                if negated:
                    return None  # "not anything": nothing to fetch
                continue
            e = alts[0] if len(alts) == 1 else Or(tuple(alts))
            parts.append(Not(e) if negated else e)
        if not parts:
            return None
        return parts[0] if len(parts) == 1 else And(tuple(parts))

    def _phrase(self, phrase: dict[str, set[str]]) -> Expr | None:
        parts: list[Expr] = []
        for cls in self.voc.class_names:
            values = sorted(phrase.get(cls, ()))
            if values:
                tokens = [Token(self.voc.token_of(v)) for v in values]
                parts.append(tokens[0] if len(tokens) == 1 else Or(tuple(tokens)))
            parts.extend(Not(Token(self.voc.token_of(v))) for v in sorted(phrase.get(NEGATED + cls, ())))
        if not parts:
            return None
        return parts[0] if len(parts) == 1 else And(tuple(parts))
