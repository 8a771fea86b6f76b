"""The words robotask knows besides the attributes' own names, once: the word forms that name an attribute value,
and the words of the conversation (yes, no, rejections, quitting, asking for help). The reader, the T5's decoding
constraints, the interaction loop and ``chat`` all read them from here, so they accept the same words."""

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
