"""When the T5 and the reader read a request differently: how much the T5 stands against the reader's reading.

The reader knows the operators' grammar; the T5 knows the phrasings it was trained on. Where their readings
differ, two measurements of the T5 are evidence for the reader: its probability of the reader's reading (a reading
it finds likely is one it nearly chose; :func:`reading_likelihood`, the least probability it gives any symbol of
the reading) and its doubt about its own reading (one minus its confidence, the least probability of a symbol it
chose). On held-out templates, where the T5 is unsure of a differing reading the reader is nearly always right, and
where it is sure the reader is right only about half the time. The support of the reader's reading is the larger of
the two (:func:`support`); :func:`agreement_table` says, on examples with a known meaning, how often acting on the
reader's reading from each threshold of support on would be right or wrong. Training picks the threshold from that
table on its held-out examples and stores it in the manifest.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from robotask.core.expr import And, Expr, Not, Or, Token, canonical, parse
from robotask.core.language.corpus import NO_PREFERENCE
from robotask.core.language.symbols import EOS, PAD, target_symbols
from robotask.core.language.t5_arrays import log_softmax
from robotask.core.language.vocabulary import word_forms
from robotask.core.resolve import truth_table

if TYPE_CHECKING:
    from robotask.core.attributes import Vocabulary

THRESHOLDS = (0.0, 0.001, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.01)
"""The thresholds a table reports (1.01: never act without a read-back)."""
MAX_WRONG_RATE = 0.001
"""The most often, among all held-out examples, that acting at once on a differing reader's reading may be wrong at
the chosen threshold."""


def support(likelihood: float, confidence: float, known: bool = False) -> float:
    """The evidence for the reader's reading: the T5's likelihood of it, or the T5's doubt about its own; 1.0 where
    the reader's reading is of a construction it is ``known`` to read right where the T5 differs
    (:func:`impossible_against`, :func:`attribute_exception`)."""
    return 1.0 if known else max(likelihood, 1.0 - confidence)


def attribute_exception(reader: Expr | None) -> bool:
    """Whether the reader's reading is attribute values and excepted attribute values, all of one object ("a key
    that isn't yellow", "a plastic one, not a green one": ``pickup_key AND NOT pickup_yellow``): where the T5
    differs, the reader's reading of this shape was right in all 171 differing cases of training's held-out
    examples (5400 per world; 45 of them below the agreement threshold), the T5's known weakness being negation
    inside a phrase."""
    if not isinstance(reader, And):
        return False
    positive = [o for o in reader.operands if isinstance(o, Token)]
    excepted = [o for o in reader.operands if isinstance(o, Not) and isinstance(o.operand, Token)]
    return bool(positive) and bool(excepted) and len(positive) + len(excepted) == len(reader.operands)


def plain_construction(reader: Expr | None, text: str, exactly: bool, voc: Vocabulary) -> bool:
    """Whether the reader's reading is of a construction it reads right wherever every word is written as it
    knows it (``exactly``) and the T5 differs:

    - negated attribute values, each alone ("not yellow, not a ball", "neither red nor green", "any colour but
      green"): ``NOT pickup_yellow AND NOT pickup_ball``;
    - a disjunction of whole phrases, each with a type noun of its own and the one after "or" with a determiner of
      its own ("the purple key or any ball"): ``pickup_ball OR pickup_purple AND pickup_key`` (not "a red or a blue
      plastic key", whose first phrase borrows its noun).

    Measured before it was used (see the README): on training's and the bench's held-out examples the reader was
    right in all 73 such differing cases without a typo (the wrong ones each misread a typo), and on the outside
    set's batches 1-14 in all 58."""
    if not exactly or reader is None:
        return False

    def single_negation(e: Expr) -> bool:
        return isinstance(e, Not) and isinstance(e.operand, Token)

    if single_negation(reader) or (isinstance(reader, And) and all(single_negation(o) for o in reader.operands)):
        return True
    if not isinstance(reader, Or):
        return False

    def typed(e: Expr) -> bool:
        if isinstance(e, Token):
            return bool(voc.token_class.get(str(e)) == "type")
        return isinstance(e, And) and any(typed(o) for o in e.operands if not isinstance(o, Not))

    said = text.lower()
    own_determiner = re.search(r"\bor\s+(?:(?:maybe|perhaps|else|possibly)\s+)?(?:the|a|an|any|that|this|some)\b", said)
    nouns = {f for f, (cls, _) in word_forms(voc).items() if cls == "type"}
    each_named = all(set(re.findall(r"[a-z]+", part)) & nouns for part in re.split(r"\bor\b", said))
    return own_determiner is not None and each_named and all(typed(o) for o in reader.operands)


def impossible_against(t5: Expr | None, reader: Expr | None, asks_or: bool, voc: Vocabulary) -> bool:
    """Whether the T5's reading fits no object of the world at all ("box AND (red OR green) AND ball") where the
    request says "or" and the reader reads a disjunction of whole phrases ("the red ball or the green box"): the
    T5's known weakness (the scope of OR over noun phrases) against a construction the reader handles, so the T5's
    reading is no evidence against the reader's. Measured on held-out examples and on the outside set before it
    was used: every such reader's reading was right (see the README)."""
    if t5 is None or not isinstance(reader, Or) or not asks_or:
        return False
    return not any(truth_table(t5, voc, False)) and any(truth_table(reader, voc, False))


def reading_symbols(expression: Expr | None, no_preference: bool, voc: Vocabulary) -> list[str]:
    """The output symbols of a reading, as the T5 would write it (canonical form; ANY for no preference)."""
    if no_preference or expression is None:
        return ["ANY"]
    return target_symbols(str(canonical(expression, voc)))


def reading_likelihood(translator: Any, texts: list[str], readings: list[list[str]]) -> list[float]:
    """Per text, the least probability the T5 gives a symbol of ``readings`` (the end included), teacher-forced
    under the world's symbols (as in training; the decoder's per-text rules are left out, so a reading the rules
    would rule out is still scored). 0.0 where a reading holds a symbol the T5 cannot write."""
    if not texts:
        return []
    ids = [[translator.symbol_ids.get(s) for s in r] + [EOS] for r in readings]
    width = max(len(r) for r in ids)
    targets = np.full((len(ids), width), PAD, dtype=np.int64)
    valid = np.zeros((len(ids), width), dtype=bool)
    unknown = [any(i is None for i in r) for r in ids]
    for row, r in enumerate(ids):
        r = [EOS if i is None else i for i in r]
        targets[row, : len(r)] = r
        valid[row, : len(r)] = True
    decoder_ids = np.concatenate([np.full((len(ids), 1), PAD, dtype=np.int64), targets[:, :-1]], axis=1)
    input_ids, mask = translator._input_ids(texts)
    runner = translator.runner
    logits = runner.logits(runner.encode(input_ids, mask), mask, decoder_ids)
    logp = log_softmax(translator.constrained_logits(logits))
    picked = np.where(valid, np.take_along_axis(logp, targets[..., None], axis=-1)[..., 0], np.float32(0))
    least = np.exp(picked.min(axis=1))
    return [0.0 if bad else float(p) for p, bad in zip(least, unknown)]


@dataclass(frozen=True)
class ThresholdRow:
    threshold: float
    examples: int
    """Examples measured."""
    differing: int
    """Of those, whose two readings differ (and the reader has one)."""
    acted: int
    """Of those, acted on at once (the T5's likelihood of the reader's reading reached the threshold)."""
    wrong: int
    """Of those acted on, the reader's reading was not the meaning."""


def agreement_table(
    supports: list[float], reader_right: list[bool], examples: int, thresholds: tuple[float, ...] = THRESHOLDS
) -> list[ThresholdRow]:
    """For the differing readings among ``examples`` (their :func:`support` and whether the reader's reading is
    right): per threshold, how many would be acted on at once and how many of those wrongly."""
    rows = []
    for t in thresholds:
        acted = [right for p, right in zip(supports, reader_right) if p >= t]
        rows.append(ThresholdRow(t, examples, len(supports), len(acted), sum(not r for r in acted)))
    return rows


def choose_threshold(table: list[ThresholdRow], max_wrong_rate: float = MAX_WRONG_RATE) -> float:
    """The lowest threshold at which acting on the reader's reading is wrong on at most ``max_wrong_rate`` of all
    the examples (never below the next threshold up from one that was wrong more often)."""
    chosen = table[-1].threshold
    for row in reversed(table):
        if row.wrong > max_wrong_rate * max(1, row.examples):
            break
        chosen = row.threshold
    return chosen


def differing_readings(translator: Any, examples: Any) -> tuple[list[float], list[bool]]:
    """On examples with a known meaning: for each whose T5 and reader readings differ (the reader having one), the
    :func:`support` of the reader's reading and whether that reading is the meaning. The examples go through
    :meth:`Translator.translate_many` as any request does, every differing reading given its support."""
    voc, kept = translator.voc, translator.agreement_threshold
    translator.agreement_threshold = 0.0  # a threshold to calibrate: every differing reading gets its support
    supports, right = [], []
    try:
        for start in range(0, len(examples), 256):
            chunk = examples[start : start + 256]
            for e, tr in zip(chunk, translator.translate_many([e.text for e in chunk])):
                if tr.support is None:
                    continue
                no_preference = e.target == NO_PREFERENCE
                want = truth_table(None if no_preference else parse(e.target), voc, no_preference)
                supports.append(tr.support)
                right.append(truth_table(tr.expression, voc, tr.no_preference) == want)
    finally:
        translator.agreement_threshold = kept
    return supports, right
