"""Normalising the words of a request before they are read: contractions, set phrases that mean something other
than their words, self-corrections, conditions that name the object, and the spelling of the world's words (typos,
clippings, words written together)."""

from __future__ import annotations

import re
from functools import cached_property

from robotask.core.attributes import Vocabulary
from robotask.core.language.lexicon import edit_cost, edit_distance, zipf
from robotask.core.language.vocabulary import (
    CUES,
    EVERYTHING,
    FETCH,
    FETCH_VERBS,
    FUNCTION_WORDS,
    HEADS,
    NEGATORS,
    NO_PREFERENCE,
    TRAILERS,
    word_forms,
)

WORD = re.compile(r"[a-z]+|[,;.!?]")
CONTRACTIONS = [
    (r"\bcan't\b", "can not"),
    (r"\bwon't\b", "will not"),
    (r"\bshan't\b", "shall not"),
    (r"n't\b", " not"),
    (r"'re\b", " are"),
    (r"'ll\b", " will"),
    (r"'ve\b", " have"),
    (r"'d\b", " would"),
    (r"'m\b", " am"),
    (r"\b(it|that|what|there|here|he|she)'s\b", r"\1 is"),
    (r"'s\b", ""),
    (r"\bdont\b", "do not"),
    (r"\bdoesnt\b", "does not"),
    (r"\bisnt\b", "is not"),
    (r"\barent\b", "are not"),
    (r"\bwont\b", "will not"),
    (r"\b(that|what|there|here)s\b", r"\1 is"),
    (r"\bim\b", "i am"),
    (r"\bive\b", "i have"),
]
FETCH_VERB = rf"(?:{'|'.join(FETCH_VERBS)})"
BACK = r"(?:it|them|that(?:\s+one)?|this(?:\s+one)?|those|these)"
"""The words by which a request refers back to the object its condition named."""
SEEING = r"(?:there\s+is|there\s+are|you\s+(?:can\s+)?(?:see|find|spot|notice)|you\s+have)"
CONDITIONS = [
    # "if there is a red ball, pick it up" / "if you see a key grab it": the condition names what is wanted and
    # the request refers back to it
    (
        rf"\b(?:if|when|whenever|in\s+case)\s+{SEEING}\s+(?P<np>[^,]*?)\s*(?:,|\bthen\b|(?=\b{FETCH_VERB}\b))"
        rf"(?P<rest>[^,;]*?)\b{BACK}\b",
        r" \g<np> ; \g<rest> ",
    ),
    # "if a yellow ball is there, get it"
    (
        rf"\b(?:if|when)\s+(?P<np>[^,]*?)\s+(?:is|are)\s+(?:there|here|around)\b\s*,?(?P<rest>[^,;]*?)\b{BACK}\b",
        r" \g<np> ; \g<rest> ",
    ),
    # "pick it up if there is a red ball"
    (rf"\b(?P<verb>{FETCH_VERB})\s+(?:it|one)(?P<up>\s+up)?\s+(?:if|when)\s+{SEEING}\b", r" \g<verb>\g<up> "),
]
"""Conditions that name the object the request then refers to: the object is what is wanted."""
AT_THE_END = r"(?=\s*(?:[,;.!?]|$))"
COURTESIES = re.compile(
    r"\b(?:if\s+(?:it\s+is|it's|its|that\s+is|that's)\s+(?:no\s+|not\s+(?:too\s+much\s+|much\s+)?(?:of\s+)?(?:a\s+|any\s+)?)"
    r"(?:trouble|bother|problem|hassle|issue)(?:\s+for\s+you)?|if\s+you\s+(?:do\s+not|don't|dont)\s+mind"
    r"|no\s+(?:rush|hurry|pressure|worries|problem)|(?:there\s+is\s+|there's\s+)?no\s+need\s+to\s+(?:hurry|rush)"
    r"|(?:i|we)(?:\s+would|\s+could|'d)(?:\s+not|n't)\s+(?:say\s+no\s+to|mind|object\s+to|turn\s+down|refuse))\b",
    re.IGNORECASE,
)
"""Courtesies that say nothing of the object but hold a negation word ("if it's no trouble", "no rush", "I wouldn't
say no to"): left out of both readings (a "no" in them negates nothing)."""
IDIOMS = [
    # wanting: "I could use a red key", "we can really use one"
    (r"\b(?:i|we)\s+(?:could|can)\s+(?:really\s+|sure\s+|definitely\s+)?use\b", " want "),
    # wanting, said as letting or helping: "let me have the green box", "help me find a key"
    (r"\b(?:let\s+(?:me|us)|lemme|help\s+(?:me|us)(?:\s+to)?)\s+(?=(?:have|get|take|grab|find|fetch|pick)\b)", " "),
    # wanting, said as what the object would do: "a green ball would make me happy", "... would hit the spot"
    (
        r"\b(?:would|will)\s+(?:really\s+|just\s+|so\s+|certainly\s+)?(?:make\s+(?:me|us)\s+(?:very\s+|so\s+|really\s+)?"
        r"(?:happy|glad)|make\s+(?:my|our)\s+(?:day|week)|hit\s+the\s+spot|do\s+the\s+trick|do\s+nicely"
        r"|go\s+down\s+(?:well|a\s+treat)|suit\s+(?:me|us)(?:\s+(?:fine|well|nicely))?)\b",
        " ",
    ),
    # no preference, said as handing the choice over: "surprise me", "up to you", "your call", "you decide"
    (
        r"\b(?:surprise\s+me|(?:it\s+is\s+)?up\s+to\s+you|dealer\s+choice|(?:your|the\s+robot)\s+(?:call|choice|pick)"
        rf"|you\s+(?:can\s+|may\s+|could\s+|should\s+)?(?:choose|decide|pick|select)(?:\s+for\s+me)?{AT_THE_END}"
        r"|(?:it\s+is\s+)?all\s+the\s+same(?:\s+to\s+me)?|(?:it\s+)?makes\s+no\s+difference(?:\s+to\s+me)?"
        r"|i\s+am\s+(?:easy|not\s+(?:fussy|picky|bothered|particular)))\b",
        " whatever ",
    ),
    # asking at leisure: "when you get a chance", "any chance of a red ball?"
    (
        r"\b(?:when(?:ever)?\s+you\s+(?:get|have)\s+a\s+(?:chance|moment|minute|second|sec)|(?:is\s+there\s+)?any\s+chance"
        r"(?:\s+of|\s+you\s+(?:could|can|would))?)\b",
        " ",
    ),
    # choosing, said of the object: "the red box is my choice"
    (r"\b(?:is|are|would\s+be)\s+my\s+(?:choice|pick|preference|selection|favourite|favorite)\b", " "),
    # "any old key": any key
    (r"\bany\s+old\b", " any "),
    # thanks, said with a measure: "thanks a million", "thanks a bunch"
    (r"\bthanks?\s+(?:you\s+)?(?:a\s+)?(?:million|bunch|ton|lot|heaps|loads)\b", " thanks "),
]
"""Set phrases whose words, read one by one, mean something else ("use" is no verb in "I could use", "surprise"
names nothing in "surprise me")."""
REPAIR = "repairmark"
"""The word that stands for a self-correction in the reader's words."""
REPAIRS = [
    # "the red ball, sorry, the red box", "a key, no wait, a ball", "the blue one, I mean the green one": what
    # follows the repair replaces what came before it (at the start, "sorry, I meant ..." repairs nothing)
    (
        r"(?:^|[,;.!?]|\s-+|\s—)\s*(?:oh\s+)?(?:no\s*,?\s*)?(?:(?:sorry|wait|oops|i\s+mean|i\s+meant|or\s+rather|"
        r"make\s+(?:that|it)|scratch\s+that|actually)\b\s*,?\s*)+",
        f" , {REPAIR} ",
    ),
    (r",\s*no\s*[,;.!]\s*(?=(?:the|a|an|that|this|my|any)\b)", f" , {REPAIR} "),  # "the red ball, no, the red box"
]
"""Self-corrections: a phrase said again in another way."""
PHRASES = [
    (
        r"\b(?:avoid|skip|ignore|forget(?:\s+about)?|pass\s+on|leave\s+out|stay\s+away\s+from|keep\s+away\s+from"
        r"|steer\s+clear\s+of|not\s+interested\s+in|hate|dislike|detest|loathe|despise|can\s+not\s+stand"
        r"|(?:am|are)\s+(?:scared|afraid|sick|tired|wary)\s+of)\b",
        " not ",
    ),  # "avoid the red ball": anything but it
    # "the red ball is not what I want": the phrase before it, negated
    (r"^(?P<np>[^,;]+?)\s+(?:is|are)\s+not\s+(?:what|the\s+one|the\s+ones|it|the\s+thing)\b[^,;]*$", r"not \g<np>"),
    (r"\b(failing that|or if not|if not|otherwise)\b", " or "),
    # "the key, unless it's purple": unless it is = but not
    (r"\bunless\s+(?:it|they|that|this|those)\s+(?:is|are|was|were|happens\s+to\s+be)\s+", " but not "),
    (r"\b(if|unless|in case|provided)\b[^,;]*", " "),  # a condition says when, not what
    (r"\b(one|any|either|some)\s+of\s+(?=the\b|those\b|these\b|my\b)", " "),
    (r"\b(as well as|along with|together with)\b", " and "),
    (r"\b(other|rather)\s+(\w+\s+)?than\b", " except "),
    (r"\binstead\s+of\b", " except "),
    (r"\bapart\s+from\b", " except "),
    (r"\b(?:anything|something|everything)(?:\s+else)?\s+(?:but|except)\b", " except "),
    (r"\b(that|which|who)\s+(is|are)\b", " "),  # a relative clause stays inside its noun phrase
    # "any box but the red one": after "any X", "but" is "except" (not "and", as in "a box but red")
    (r"\b((?:any|every)\s+(?:[a-z]+\s+){0,3}?[a-z]+)\s+but\s+(?!not\b)", r"\1 except "),
]
"""Several words that do the work of one."""
REAL_WORD_ZIPF = 3.5
"""From this frequency on, a word one wrong letter away from an attribute word is a word of its own ("bell")."""


def contracted(text: str) -> str:
    """``text`` in lower case, without its courtesies, contractions written out ("that's" -> "that is")."""
    text = without_courtesies(text.lower().replace("’", "'"))
    for pattern, repl in CONTRACTIONS:
        text = re.sub(pattern, repl, text)
    return text


def without_courtesies(text: str) -> str:
    """``text`` without the courtesies that say nothing of the object (:data:`COURTESIES`); what both readings
    read."""
    return COURTESIES.sub(" ", text)


class Normaliser:
    """The words of a request as the parser reads them: contractions expanded, set phrases rewritten, typos and
    clippings of the world's words mended."""

    def __init__(self, voc: Vocabulary, known: set[str], foreign: set[str]) -> None:
        self.voc, self.known, self.foreign = voc, known, foreign

    @cached_property
    def forms(self) -> dict[str, tuple[str, str]]:
        """Each word form that names an attribute value -> (class, value): values, plurals, synonyms."""
        return word_forms(self.voc)

    def words(self, text: str) -> list[str]:
        """The words of ``text`` (contractions expanded, typos of meaning words corrected, joined words split)."""
        return self._words(contracted(text))

    def _words(self, text: str) -> list[str]:
        """:meth:`words` of a text already contracted (:func:`contracted`)."""
        text = re.sub(r"[a-z]+", lambda m: self._cue(m.group(0)), text)
        text = re.sub(
            r"\b(?:that|which)\s+(?:is|are)\s+(?:(?:just|really|both|only|all)\s+)?([a-z]+)\s+and\s+"
            r"(?:(?:just|really|also)\s+)?([a-z]+)\b",
            lambda m: m.group(1) + " " + m.group(2) if {m.group(1), m.group(2)} <= set(self.forms) else m.group(0),
            text,
        )  # "a key that is red and metal": one phrase, not two
        text = self._glue(text)
        for phrase, repl in (*IDIOMS, *REPAIRS, *CONDITIONS, *PHRASES):
            text = re.sub(phrase, repl, text)
        text = re.sub(self._shared_type, r"\1 or likewise ", text)
        return [part for w in WORD.findall(text) for part in self._split(w)]

    @cached_property
    def _shared_type(self) -> re.Pattern:
        """A type noun straight after "or" and another type noun ("a red ball or key"): the second noun shares the
        first one's attributes (marked "likewise"); with a determiner ("a red ball or a key") it does not."""
        types = "|".join(sorted((f for f, (cls, _) in self.forms.items() if cls == "type"), key=len, reverse=True))
        return re.compile(
            rf"\b({types})\s+or\s+(?:(?:maybe|perhaps|possibly|else|just|even|failing that)\s+)?"
            rf"(?=(?:{types})\b)"
        )

    def written_exactly(self, text: str) -> bool:
        """Whether every word of ``text`` is one the reader knows as written: no typo, clipping, joined or unknown
        word (on held-out examples, nearly every wrong reading of the reader's comes from a misread typo)."""
        return all(w in self._plain_words for w in re.findall(r"[a-z]+", contracted(text)))

    @cached_property
    def _plain_words(self) -> set[str]:
        """Every word the reader knows as written."""
        return (
            self.known
            | set(self.forms)
            | FETCH
            | TRAILERS
            | FUNCTION_WORDS
            | HEADS
            | NEGATORS
            | EVERYTHING
            | NO_PREFERENCE
            | {"or", "either", "else", "otherwise", "and", "but", "while", "with", "non"}
        )

    def _cue(self, word: str) -> str:
        """A typo of a word that changes the meaning ("oter" than, "exept", "ither") corrected to it: the cheapest
        edit, unique."""
        if word in self.known or word in self.forms or len(word) < 4 or word in CUES or word == REPAIR:
            return word
        if any(edit_cost(word, k) is not None for k in self.known if len(k) >= 3 and k not in CUES):
            return word  # "ther" may as well be "the" as "other"
        costs = {c: edit_cost(word, c) for c in CUES}
        costs = {c: k for c, k in costs.items() if k is not None}
        if not costs:
            return word
        found = {c: k for c, k in costs.items() if k is not None}
        best = min(found.values())
        fixes = [c for c, k in found.items() if k == best]
        return fixes[0] if len(fixes) == 1 else word

    @staticmethod
    def _glue(text: str) -> str:
        """Words that tie a clause to its noun, typos included: "that is" / "which are" (a relative clause, joined by
        AND) and "other than" (except)."""
        words = text.split()
        out = []
        i = 0
        while i < len(words):
            w = words[i]
            nxt = words[i + 1] if i + 1 < len(words) else ""
            core = re.sub(r"[^a-z]", "", w)
            if (
                nxt in ("is", "are")
                and core
                and core not in ("it", "what", "there", "here", "this")
                and (edit_cost(core, "that") is not None or edit_cost(core, "which") is not None or core == "who")
            ):
                out.append(" ")
                i += 2
                continue
            if core in ("other", "rather"):
                ahead = [re.sub(r"[^a-z]", "", x) for x in words[i + 1 : i + 3]]
                hit = next(
                    (k for k, x in enumerate(ahead) if x and len(x) <= 5 and edit_cost(x, "than") is not None), None
                )
                if hit is not None:
                    out.append(" except ")
                    i += 2 + hit
                    continue
            out.append(w)
            i += 1
        return " ".join(out)

    def _split(self, word: str) -> list[str]:
        """A word written together with its neighbour ("redball", "pickup", "upthe"), split at the one place where
        both halves are words this world knows; else the word itself."""
        if word in self.known or word in self.forms or len(word) < 5 or word == REPAIR:
            return [word]
        vocab = self.known | set(self.forms)
        cuts = [(word[:i], word[i:]) for i in range(2, len(word) - 1) if word[:i] in vocab and word[i:] in vocab]
        return list(cuts[0]) if len(cuts) == 1 else [word]

    def _typo(self, word: str) -> str | None:
        """The attribute form ``word`` is a typo of: the cheapest edit (a dropped, doubled or swapped letter before a
        wrong one), unique; None otherwise."""
        if len(word) < 3 or word in self.foreign:
            return None
        costs = {}
        english = zipf(word) >= REAL_WORD_ZIPF  # "bell" is a word, not a wrong letter in "ball"
        for form in self.forms:
            c = edit_cost(word, form)
            if c is not None and (c < 1.0 or not english):
                costs[form] = c
        if not costs:
            return None
        best = min(costs.values())
        winners = {self.forms[f] for f, c in costs.items() if c == best}
        if len(winners) != 1:
            return None
        return next(f for f, c in costs.items() if c == best)

    def _clipped(self, word: str) -> str | None:
        """The attribute word that ``word`` is a clipping of ("bx": box, "purp": purple): same first letter, its
        letters in order, one value only; None otherwise."""
        fits = self._clipping_forms(word)
        if len(set(fits.values())) != 1:
            return None
        return min(fits, key=len)

    def _misspelt(self, word: str) -> str | None:
        """The attribute form ``word`` is two letters off ("metle": metal), where it is the one value that close (and
        none is one letter off): a word of five letters or more, of the same first letter, no English word of its
        own; read back, never acted on at once. None otherwise."""
        if len(word) < 5 or word in self.foreign or zipf(word) >= REAL_WORD_ZIPF or not word.isalpha():
            return None
        near = {
            form: value
            for form, value in self.forms.items()
            if len(form) >= 4 and form[0] == word[0] and edit_distance(word, form) <= 2
        }
        if len(set(near.values())) != 1:
            return None
        return min(near, key=lambda f: edit_distance(word, f))

    def _clippings(self, word: str) -> int:
        """How many attribute values ``word`` may be a clipping of (see :meth:`_clipped`)."""
        return len(set(self._clipping_forms(word).values()))

    def _clipping_forms(self, word: str) -> dict[str, tuple[str, str]]:
        """The attribute forms longer than ``word`` that start with its first letter and hold its letters in order
        (none for a word of one letter, of the wider world's attributes, or not of letters alone)."""
        if len(word) < 2 or word in self.foreign or not word.isalpha():
            return {}

        def inside(short: str, long: str) -> bool:
            letters = iter(long)
            return all(c in letters for c in short)

        return {
            form: self.forms[form]
            for form in self.forms
            if len(form) > len(word) and form[0] == word[0] and inside(word, form)
        }

    def _typo_of_known(self, word: str) -> bool:
        """A typo of a known word that names nothing ("teh", "plese"); a common English word is itself ("hat")."""
        return (
            len(word) >= 3
            and zipf(word) < 4.0
            and any(edit_cost(word, k) is not None for k in self.known if len(k) >= 3)
        )
