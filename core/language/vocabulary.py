"""Every list of words robotask knows besides the attributes' own names, each word once, as data: the word forms
that name an attribute value; the words of the conversation (yes, no, rejections, quitting, asking for help); the
reader's word classes (verbs of fetching, going and putting, negators, heads, relations, history, function words);
and the template corpus's words (determiners, fillers, attribute words of the wider world). The reader, the verb
reader (:mod:`.task`), the T5's corpus and decoding constraints, the interaction loop and ``chat`` all read them
from here, so they accept the same words; a list built from others says so in code, not by listing a word again."""

from __future__ import annotations

from functools import cache

from robotask.core.attributes import Vocabulary

SYNONYMS = {"gray": "grey", "metallic": "metal", "plastics": "plastic", "metals": "metal"}
"""Words that name a value under another spelling (plurals of types are formed, not listed)."""

EXAMPLE_ANSWER = '"the red one"'
"""The example answer of a refusal; a question about options replaces it with one of its own (:func:`example_for`)."""


def example_for(message: str, option: str, by_type: bool) -> str:
    """``message`` with its example answer drawn from the options at hand ("the blue one", "the ball")."""
    return message.replace(EXAMPLE_ANSWER, f'"the {option}"' if by_type else f'"the {option} one"')


YES = ("yes", "y", "yeah", "yep", "yup", "right", "correct", "sure", "ok", "okay", "exactly", "indeed", "please")
"""Words that accept a reading read back."""
NO = ("no", "nope", "n", "wrong")
"""Words that turn a reading down."""
REJECTIONS = ("no", "nope", "wrong", "not that", "not this", "n")
"""How a reply that turns a pick down begins ("no, the blue one")."""
QUIT_WORDS = ("quit", "exit", "bye", "q")
HELP_WORDS = ("help", "?", "h")


@cache
def _forms(voc: Vocabulary) -> tuple[tuple[str, tuple[str, str]], ...]:
    out: dict[str, tuple[str, str]] = {}
    for cls in voc.classes:
        for value in cls.values:
            out[value] = (cls.name, value)
            if cls.name == "type":
                out[value + "s"] = out[value + "es"] = (cls.name, value)
    for word, value in SYNONYMS.items():
        for cls in voc.classes:
            if value in cls.values:
                out[word] = (cls.name, value)
    return tuple(out.items())


def word_forms(voc: Vocabulary) -> dict[str, tuple[str, str]]:
    """Each word form that names an attribute value of ``voc`` -> (class, value): the values, the plurals of types,
    the synonyms.

    >>> from robotask.core.attributes import vocabulary
    >>> word_forms(vocabulary("three"))["metallic"], word_forms(vocabulary("two"))["keys"]
    (('material', 'metal'), ('type', 'key'))
    """
    return dict(_forms(voc))


FETCH_VERBS = ("pick", "grab", "get", "fetch", "bring", "take", "hand", "give", "collect", "lift", "pass", "retrieve")
"""The verbs of fetching, as the reader reads them."""
FETCH_VERBS_OF_TASKS = (*(v for v in FETCH_VERBS if v not in ("collect", "lift", "retrieve")), "find")
"""The verbs of fetching that keep a request's first word from being mended into a verb of going or putting."""
GOING_VERBS = ("go", "walk", "head", "approach")
PLACING_VERBS = ("move", "put", "place", "drop", "release")
TASK_VERBS = (*GOING_VERBS, *PLACING_VERBS)
"""The verbs of the requests other than a pickup (going to, putting next to, dropping), whose typos are mended."""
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
OTHER_VERBS = {
    "open",
    "close",
    "shut",
    "push",
    "pull",
    "throw",
    "toss",
    "kick",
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
"""Verbs the robot cannot carry out (refused by name)."""
VERBS = OTHER_VERBS | set(PLACING_VERBS)
"""Every verb the reader refuses inside an object phrase."""
FETCH = {
    *FETCH_VERBS,
    *FETCH_VERBS_OF_TASKS,
    GOING_VERBS[0],  # "go and get the ball"
    "up",
    "choose",
    "select",
    "want",
    "need",
    "like",
    "prefer",
    "have",
    "gimme",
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
"""The words of a request to fetch that say nothing of the object."""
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
DEGREES = {"not", "too", "very", "so", "quite", "really", "rather", "fairly", "pretty", "extra", "super"}
"""Words before an adjective said of the object after its noun ("a key, not too heavy")."""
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

GENERIC_NOUNS = ["object", "thing", "item", "one"]

CORPUS_DETERMINERS = ["the", "a", "that", "this"]
"""The determiners of the template corpus."""

FILLERS = ["just", "um", "uh", "now", "then", "quickly", "kindly", "also", "ok", "so", "well"]

EXTRA_WORDS = FILLERS + [
    "gray",
    "and",
    "or",
    "not",
    "but",
    "isn't",
    "that's",
    "thanks",
    "else",
    "other",
    "than",
    "in",
    "non",
    "coloured",
    "made",
    "of",
    "which",
    "is",
    "me",
    "you",
    "for",
    "it",
    "fine",
    "will",
    "do",
]

# Attribute words of the wider world that name nothing in these worlds: the translator rejects them by name.
FOREIGN_ATTRIBUTE_WORDS = {
    "orange",
    "pink",
    "white",
    "black",
    "brown",
    "cyan",
    "magenta",
    "violet",
    "indigo",
    "teal",
    "turquoise",
    "maroon",
    "beige",
    "silver",
    "golden",
    "gold",
    "navy",
    "olive",
    "lime",
    "crimson",
    "scarlet",
    "lavender",
    "wooden",
    "wood",
    "glass",
    "paper",
    "cardboard",
    "rubber",
    "leather",
    "stone",
    "ceramic",
    "porcelain",
    "cotton",
    "wool",
    "steel",
    "iron",
    "copper",
    "aluminium",
    "aluminum",
    "fabric",
    "marble",
    "clay",
    "purple",
    "yellow",
    "grey",
    "gray",
    "metal",
    "metallic",
    "plastic",
}

TEMPLATE_HEADS = ["thing", "object", "item"]
"""The heads of the compositional templates' noun phrases."""

TEMPLATE_PLURAL_HEADS = ["things", "objects", "items"]
"""Heads of a phrase without a type ("one" is left out: after a phrase with a type it takes that type)."""

OPERATOR_WORDS = {
    "NOT": {
        "not",
        "no",
        "non",
        "nor",
        "neither",
        "never",
        "nothing",
        "but",
        "except",
        "other",
        "than",
        "without",
        "apart",
        "besides",
        "excluding",
    },
    "OR": {"or", "either", "else"},
}
