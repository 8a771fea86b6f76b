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
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from robotask.core.attributes import Vocabulary
from robotask.core.expr import And, Expr, Not, Or, Token, canonical
from robotask.core.kinds import ErrorKind
from robotask.core.language.lexicon import edit_cost, edit_distance, zipf
from robotask.core.language.vocabulary import word_forms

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
FETCH_VERBS = ("pick", "grab", "get", "fetch", "bring", "take", "hand", "give", "collect", "lift", "pass", "retrieve")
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
HEADS = {
    "one",
    "ones",
    "thing",
    "things",
    "object",
    "objects",
    "item",
    "items",
    "stuff",
    "something",
    "anything",
    "everything",
    "colour",
    "color",
    "colours",
    "colors",
    "kind",
    "sort",
    "type",
    "material",
}
NEGATORS = {"not", "no", "without", "except", "excluding", "never", "nothing", "none", "neither", "nor", "besides"}
EVERYTHING = {"anything", "everything", "all", "any", "whatever", "whichever", "colour", "color", "kind", "sort"}
NO_PREFERENCE = {
    "either",
    "whichever",
    "whatever",
    "any",
    "anything",
    "mind",
    "matter",
    "care",
    "dont",
    "preference",
    "indifferent",
    "both",
}
RELATIONS = {
    "left",
    "right",
    "next",
    "beside",
    "besides",
    "behind",
    "front",
    "near",
    "nearest",
    "closest",
    "nearer",
    "closer",
    "far",
    "farthest",
    "furthest",
    "farther",
    "further",
    "second",
    "third",
    "fourth",
    "biggest",
    "smallest",
    "largest",
    "bigger",
    "smaller",
    "larger",
    "big",
    "small",
    "large",
    "little",
    "huge",
    "tall",
    "top",
    "bottom",
    "above",
    "below",
    "under",
    "underneath",
    "between",
    "middle",
    "corner",
    "side",
    "row",
    "wall",
    "away",
    "opposite",
    "around",
    "across",
    "facing",
    "upper",
    "lower",
    "other",
    "first",
    "best",
    "worst",
    "beneath",
    "atop",
    "inside",
    "outside",
    "within",
    "beyond",
    "against",
    "among",
    "amongst",
}
HISTORY = {
    "before",
    "earlier",
    "again",
    "usual",
    "yesterday",
    "previous",
    "previously",
    "same",
    "last",
    "ago",
    "already",
    "once",
}
SEQUENCE = {
    "then",
    "afterwards",
    "both",
    "all",
    "every",
    "each",
    "plus",
    "two",
    "three",
    "four",
    "five",
    "several",
    "many",
    "pair",
    "couple",
}
VERBS = {
    "drop",
    "open",
    "close",
    "shut",
    "put",
    "place",
    "push",
    "pull",
    "throw",
    "toss",
    "kick",
    "move",
    "unlock",
    "lock",
    "paint",
    "break",
    "hide",
    "stack",
    "shake",
    "roll",
    "spin",
    "hit",
    "touch",
    "clean",
    "wash",
    "eat",
    "fill",
    "empty",
    "cut",
    "fold",
    "point",
    "look",
    "watch",
    "leave",
    "release",
    "swap",
    "turn",
    "rotate",
    "bounce",
    "smash",
    "destroy",
    "build",
    "make",
    "count",
    "arrange",
    "store",
    "show",
    "sell",
    "buy",
    "wrap",
    "cook",
    "use",
}
FETCH = {
    "pick",
    "up",
    "grab",
    "get",
    "fetch",
    "bring",
    "hand",
    "pass",
    "give",
    "take",
    "retrieve",
    "collect",
    "lift",
    "find",
    "choose",
    "select",
    "want",
    "need",
    "like",
    "prefer",
    "have",
    "gimme",
    "go",
    "would",
    "could",
    "can",
    "please",
    "me",
    "i",
    "you",
    "the",
    "a",
    "an",
    "for",
    "it",
    "is",
    "that",
    "this",
    "my",
    "of",
    "made",
    "in",
    "over",
    "there",
    "here",
    "so",
    "ok",
    "okay",
    "now",
    "just",
    "then",
    "obtain",
    "acquire",
    "procure",
    "snag",
    "nab",
    "carry",
    "deliver",
    "gather",
    "hold",
    "grasp",
    "seize",
    "pluck",
    "scoop",
}
DETERMINERS = {"the", "a", "an", "that", "this", "those", "these", "my", "your", "some", "any", "its", "of"}
FUNCTION_WORDS = {
    "am",
    "was",
    "were",
    "been",
    "being",
    "does",
    "did",
    "shall",
    "should",
    "might",
    "may",
    "must",
    "has",
    "had",
    "having",
    "got",
    "we",
    "us",
    "our",
    "they",
    "he",
    "she",
    "his",
    "her",
    "their",
    "yours",
    "ours",
    "at",
    "on",
    "by",
    "about",
    "into",
    "onto",
    "to",
    "as",
    "from",
    "if",
    "when",
    "really",
    "only",
    "even",
    "still",
    "also",
    "probably",
    "certainly",
    "definitely",
    "preferably",
    "ideally",
    "exactly",
    "simply",
    "very",
    "quite",
    "mostly",
    "basically",
    "literally",
    "obviously",
    "surely",
    "absolutely",
    "totally",
    "seriously",
    "soon",
    "single",
    "particular",
    "specific",
    "certain",
    "hmm",
    "hm",
    "um",
    "umm",
    "uh",
    "uhh",
    "er",
    "erm",
    "oh",
    "ah",
    "ooh",
    "well",
    "yeah",
    "yes",
    "yep",
    "yup",
    "alright",
    "hey",
    "hi",
    "hello",
    "oi",
    "yo",
    "maybe",
    "perhaps",
    "actually",
    "honestly",
    "anyway",
    "sure",
    "wow",
}
"""Pronouns, auxiliaries, prepositions, adverbs of degree and certainty, adjectives that pick without describing
("a particular key") and interjections ("hmm", "oh"): words that never name an object or an attribute of one."""
CHOOSING = (
    r"(?:like|likes|want|wants|prefer|choose|fancy|pick|see|find|spot|can|could|will|would|may|might|think|"
    r"reckon|mean|have|need|get|grab|bring|fetch|mind|care|please|are|am|is|do|feel|wish|say|said|"
    r"asked|requested|wanted|meant|ordered|guess|suppose|believe|hope|expect|imagine|bet|know|must|should)"
)
"""Verbs after "the ball you ..." that choose the object rather than tell its history."""
DEGREES = {"not", "too", "very", "so", "quite", "really", "rather", "fairly", "pretty", "extra", "super"}
"""Words before an adjective said of the object after its noun ("a key, not too heavy")."""
CLOSING = re.compile(
    r"\b(?:(?:that|this)\s+(?:is|will\s+be|would\s+be)\s+(?:everything|all|it)|(?:we|i)\s+(?:are|am)\s+"
    r"(?:done|finished|all\s+set)|all\s+done|nothing\s+(?:else|more))\b"
)
"""Words that end a conversation ("that's everything", "nothing else"): with no attribute word, no request."""
VERB_OPENERS = {"please", "pls", "plz", "kindly", "you", "u", "to", "and", "then", "go", "now", "robot"}
"""Words after which an unknown word followed by the object is a verb ("please squeeze the ball", "could you wipe
the key", "go polish it")."""
TRAILERS = {"please", "pls", "thanks", "thank", "now", "then", "too", "instead", "thx"}
CUES = {
    "other",
    "except",
    "without",
    "either",
    "neither",
    "rather",
    "never",
    "nothing",
    "excluding",
    "whichever",
    "whatever",
    "matter",
    "instead",
    "apart",
}
"""Words whose typos are corrected before reading, because they change the meaning."""
EXCEPTIONS = {"except", "excluding", "besides", "without"}
"""Negators that open a list of exceptions: "and" goes on with the list."""
NEGATED = "not "
"""A phrase's key prefix for the values its "non-" words exclude ("non-red": "not colour" -> {red})."""
REAL_WORD_ZIPF = 3.5
"""From this frequency on, a word one wrong letter away from an attribute word is a word of its own ("bell")."""
MIN_ZIPF = 2.5
"""The least English word frequency (wordfreq's Zipf scale) at which an unknown word counts as harmless."""


@dataclass
class Reading:
    """The reader's outcome for one text."""

    expression: Expr | None = None
    """The meaning (None: no reading)."""
    no_preference: bool = False
    error_kind: ErrorKind | None = None
    """Why there is no reading."""
    words: list[str] = field(default_factory=list)
    """The words that caused the error (the relation, the verb, the unknown words)."""
    operators: bool = False
    """Whether the reading used NOT or OR (where the T5 is weakest)."""
    guessed: dict[str, str] = field(default_factory=dict)
    """Words read as clipped or misspelt attribute words ("bx": box, "metle": metal): a reading to be read back, never
    acted on at once."""
    skipped: list[str] = field(default_factory=list)
    """Unknown ordinary words left out of the reading ("the green ball this time", "the shiny key"): a reading to be
    read back with the words named, never acted on at once."""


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


@dataclass
class _Word:
    kind: str  # attr, head, or, not, non, likewise, sep, repair, ignore, any, unknown
    text: str
    cls: str | None = None
    value: str | None = None


class Reader:
    """Reads requests of one world."""

    def __init__(self, voc: Vocabulary, known: set[str], foreign: set[str]) -> None:
        self.voc, self.known, self.foreign = voc, known, foreign

    @cached_property
    def forms(self) -> dict[str, tuple[str, str]]:
        """Each word form that names an attribute value -> (class, value): values, plurals, synonyms."""

        return word_forms(self.voc)

    # --- words ------------------------------------------------------------------------------------------------

    def words(self, text: str) -> list[str]:
        """The words of ``text`` (contractions expanded, typos of meaning words corrected, joined words split)."""
        return self._words(_contracted(text))

    def _words(self, text: str) -> list[str]:
        """:meth:`words` of a text already contracted (:func:`_contracted`)."""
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

    def written_exactly(self, text: str) -> bool:
        """Whether every word of ``text`` is one the reader knows as written: no typo, clipping, joined or unknown
        word (on held-out examples, nearly every wrong reading of the reader's comes from a misread typo)."""
        return all(w in self._plain_words for w in re.findall(r"[a-z]+", _contracted(text)))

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

    def classify(self, word: str) -> _Word:
        """What one word is (a typo taken for the word it is one of)."""
        if word in ",;.!?":
            return _Word("sep", word)
        if word == REPAIR:
            return _Word("repair", word)
        if word in self.foreign:  # an attribute word of the wider world: never a typo of a known word
            return _Word("unknown", word)
        if word in self.forms:
            cls, value = self.forms[word]
            return _Word("attr", word, cls, value)
        if word in HEADS:
            return _Word("head", word)
        if word in ("or", "either", "else", "otherwise"):
            return _Word("or", word)
        if word == "non":
            return _Word("non", word)
        if word == "likewise":
            return _Word("likewise", word)
        if word in NEGATORS:
            return _Word("not", word)
        if word in ("and", "but", "while", "with"):
            return _Word("sep", word)
        if (
            word in self.known
            or word in FETCH
            or word in TRAILERS
            or word in EVERYTHING
            or word in NO_PREFERENCE
            or word in FUNCTION_WORDS
        ):
            return _Word("ignore", word)
        typo = self._typo(word)
        if typo is not None:
            cls, value = self.forms[typo]
            return _Word("attr", word, cls, value)
        if self._typo_of_known(word):
            return _Word("ignore", word)
        return _Word("unknown", word)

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

    # --- reading ----------------------------------------------------------------------------------------------

    def read(self, text: str, _guess: bool = False) -> Reading:
        contracted = _contracted(text)
        words = self._words(contracted)
        if not any(c.isalpha() for c in text):
            return Reading(error_kind=ErrorKind.NOT_AN_INSTRUCTION)
        found = self._several(words) or self._unsupported(words)
        if found is not None:
            return found
        if CLOSING.search(contracted) and not any(w in self.forms for w in words):
            return Reading(error_kind=ErrorKind.NOT_AN_INSTRUCTION)  # "cheers, that's everything": the end, not "any"
        classified = [self.classify(w) for w in words]
        found = self._unknown_use(classified)
        if found is not None:
            return found
        unknown = [c.text for c in classified if c.kind == "unknown"]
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
        items = [c for c in classified if c.kind not in ("ignore", "unknown")]
        if not any(c.kind in ("attr", "head") for c in items):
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
        if expr is None and operators and any(c.kind == "not" for c in items):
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

    def _unknown_use(self, classified: list[_Word]) -> Reading | None:
        """An unknown word whose place says what it does, never read past: a verb ("squeeze the ball", "could you
        wipe the red key"), a comparison ("the key lighter than the box"), a superlative ("the oldest box", "the
        lightest of the boxes") or what is picked out of the phrase after "of" ("the handle of the box")."""
        for i, c in enumerate(classified):
            if c.kind != "unknown" or zipf(c.text) < MIN_ZIPF:
                continue  # a rare or invented word is named as unknown wherever it stands
            before = classified[i - 1] if i else None
            after = classified[i + 1] if i + 1 < len(classified) else None
            if after is not None and after.text == "than":
                return Reading(error_kind=ErrorKind.UNSUPPORTED_RELATION, words=[c.text])
            if before is not None and before.text in ("the", "your", "my") and _superlative(c.text):
                return Reading(error_kind=ErrorKind.UNSUPPORTED_RELATION, words=[c.text])
            opens = before is None or (before.kind == "sep" and before.text in ",;.!?") or before.text in VERB_OPENERS
            names = after is not None and (
                after.kind == "attr"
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
                and (classified[i + 2].text in DETERMINERS or classified[i + 2].kind == "attr")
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

    def _content_words(self, classified: list[_Word]) -> tuple[list[str], list[str]]:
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
            if c.kind != "unknown":
                continue
            if c.text in self.foreign:
                refused.append(c.text)
                continue
            before = classified[i - 1] if i else None
            after = classified[i + 1] if i + 1 < len(classified) else None
            # after a determiner or an adjective ("the red chair"), not after the noun ("the red box asap")
            noun_place = before is not None and (
                (before.kind == "attr" and before.cls != "type") or before.text in DETERMINERS or before.text == "with"
            )  # "the ball with stripes"
            if (
                before is not None
                and before.text in DEGREES
                and (after is None or after.kind == "sep")
                and not c.text.endswith("ly")
            ):  # "quite urgently": an adverb, said of the asking
                # "a key, not too heavy": said of the object, as an adjective after the noun (not "I'm not fussed")
                k = i - 1
                while k >= 0 and classified[k].text in DEGREES:
                    k -= 1
                noun_place = k >= 0 and (classified[k].kind in ("sep", "head") or classified[k].cls == "type")
            # the end of the request, or a separator straight after an adjective and the word ("a blue cup, please";
            # "my favourite, the red ball" names no object in "favourite")
            ends = (
                after is None
                or after.text in TRAILERS
                or after.text in (".", "!", "?")
                or (after.kind == "sep" and before is not None and before.kind == "attr")
            )
            # a word between a determiner and the noun describes the object ("the shiny key", "an ugly red box")
            described = after is not None and (
                (after.kind == "head" and after.text not in EVERYTHING) or after.kind == "attr"
            )
            adjective_place = before is None or before.kind == "attr" or before.text in DETERMINERS
            clipped = self._clippings(c.text) > 0  # "bl": maybe an attribute word, clipped; never left out
            if noun_place and ends:
                if not self._after_whole_phrase(classified, i) or clipped:
                    refused.append(c.text)
                elif not _for_someone(classified, i):  # "the green box for my dad": not which object, not asked
                    skipped.append(c.text)
            elif described and adjective_place:
                (refused if clipped else skipped).append(c.text)
        refused = list(dict.fromkeys(refused))
        return refused, [w for w in dict.fromkeys(skipped) if w not in refused]

    @staticmethod
    def _after_whole_phrase(classified: list[_Word], i: int) -> bool:
        """Whether the unknown noun at ``i`` heads a phrase of its own (no attribute word in it) that follows a
        noun phrase with a noun of this world: "the blue key for the door", not "the red chair", "the box with
        the red lid" or "fetch the pen"."""
        for c in reversed(classified[:i]):
            if c.kind == "head" or (c.kind == "attr" and c.cls == "type"):
                return True
            if c.kind == "sep" and c.text in ",;":  # "the red ball, my friend"
                continue
            if c.kind in ("attr", "sep", "or", "not", "non", "unknown", "repair"):
                return False
        return False

    def _parse(self, items: list[_Word]) -> tuple[Expr | None, bool]:
        """Groups joined by AND; each an optional NOT over a disjunction of noun phrases."""
        st = _Groups()
        for k, item in enumerate(items):
            if item.kind == "non":  # "the non-red ball": the next attribute word is negated inside the phrase
                continue
            if item.kind == "likewise":  # "a red ball or key": the key is red too
                if len(st.phrases) > 1:
                    for cls, values in st.phrases[-2].items():
                        if cls != "type":
                            st.phrases[-1].setdefault(cls, set(values))
            elif item.kind == "attr" and k and items[k - 1].kind == "non":
                assert item.cls is not None and item.value is not None  # an attribute word names both
                st.phrases[-1].setdefault(NEGATED + item.cls, set()).add(item.value)
                st.operators = True
            elif item.kind == "attr":
                assert item.cls is not None and item.value is not None
                st.phrases[-1].setdefault(item.cls, set()).add(item.value)
                if item.cls == "type":
                    st.heads[-1] = st.heads[-1] or "type"
            elif item.kind == "head":
                st.heads[-1] = st.heads[-1] or item.text
                st.previous_everything = item.text in EVERYTHING
            elif item.kind == "or":
                if item.text != "either" and (st.phrases[-1] or st.heads[-1]):
                    st.alternative()
            elif item.kind == "not":
                if item.text == "no" and k + 1 < len(items) and items[k + 1].kind == "sep":
                    continue  # "no, not the box": an interjection
                if st.phrases[-1] or st.heads[-1]:
                    st.close()
                st.negated, st.operators, st.exception = True, True, item.text
            elif item.kind == "sep":
                self._separator(st, items, k)
            elif item.kind == "repair" and any(i.kind in ("attr", "head") for i in items[k + 1 :]):
                st.close()
                said = [p["type"] for _, phrases, _ in st.groups for p in phrases if p.get("type")]
                st.repaired_type = set(said[-1]) if said else st.repaired_type
                st.groups, st.negated = [], False
        st.close()
        if not st.groups:
            return None, st.operators
        return self._meaning(st.groups, st.repaired_type), st.operators

    def _separator(self, st: _Groups, items: list[_Word], k: int) -> None:
        """A separator (a comma, "but", "and", a full stop) usually ends a group; where the words go on it does not."""
        item = items[k]
        nxt = items[k + 1] if k + 1 < len(items) else None
        if k and items[k - 1].kind == "or":
            return  # "or, failing that, a box": the disjunction goes on
        if item.text == "but" and st.previous_everything and not (st.phrases[-1] and any(st.phrases[-1].values())):
            st.close()  # "anything but a box": but = except
            st.negated, st.operators = True, True
            return
        if nxt is not None and nxt.kind == "or" and nxt.text != "either":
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
    def _attributes_follow(items: list[_Word], k: int) -> bool:
        """After the comma at ``k``, only attribute words of no type and "or" ("any ball, red or green"): they
        describe the noun before the comma rather than name alternatives to it."""
        rest = [i for i in items[k + 1 :] if i.kind != "ignore" and not (i.kind == "sep" and i.text in ".!?")]
        return bool(rest) and all(i.kind == "or" or (i.kind == "attr" and i.cls != "type") for i in rest)

    @staticmethod
    def _list_continues(items: list[_Word], k: int) -> bool:
        """A comma inside a list of alternatives ("red, blue or green"): an "or" follows before any other
        separator, and no negation."""
        for item in items[k + 1 :]:
            if item.kind == "or":
                return True
            if item.kind in ("sep", "not"):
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


def _for_someone(classified: list[_Word], i: int) -> bool:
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


def _contracted(text: str) -> str:
    """``text`` in lower case, without its courtesies, contractions written out ("that's" -> "that is")."""
    text = without_courtesies(text.lower().replace("’", "'"))
    for pattern, repl in CONTRACTIONS:
        text = re.sub(pattern, repl, text)
    return text


def without_courtesies(text: str) -> str:
    """``text`` without the courtesies that say nothing of the object (:data:`COURTESIES`); what both readings
    read."""
    return COURTESIES.sub(" ", text)
