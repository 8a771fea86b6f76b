"""The evidence for acting on the reader's reading where the T5 reads a request otherwise."""

from __future__ import annotations

import torch

from robotask.core.attributes import TWO
from robotask.core.expr import parse
from robotask.core.language.agreement import (
    THRESHOLDS,
    agreement_table,
    attribute_exception,
    choose_threshold,
    impossible_against,
    plain_construction,
    reading_likelihood,
    reading_symbols,
    support,
)
from robotask.core.language.model import Translator, TranslatorConfig
from robotask.core.language.training import build_t5


def _tiny() -> Translator:
    torch.manual_seed(0)
    config = TranslatorConfig(world="two", d_model=32, d_ff=32, num_layers=1, num_decoder_layers=1)
    return Translator(build_t5(config, TWO), TWO, {"metrics": {}})


def test_the_table_counts_what_each_threshold_acts_on():
    table = agreement_table(
        [0.9, 0.5, 0.05, 0.0], [True, False, True, False], examples=10, thresholds=(0.0, 0.1, 0.6, 1.01)
    )
    assert [(r.acted, r.wrong) for r in table] == [(4, 2), (2, 1), (1, 0), (0, 0)]
    assert all(r.differing == 4 and r.examples == 10 for r in table)
    assert choose_threshold(table, max_wrong_rate=0.0) == 0.6
    assert choose_threshold(table, max_wrong_rate=0.1) == 0.1  # one wrong in ten examples is allowed
    assert choose_threshold(agreement_table([], [], examples=5)) == THRESHOLDS[0]  # nothing differs: nothing wrong


def test_a_threshold_is_never_chosen_below_one_that_was_wrong():
    table = agreement_table([0.95, 0.4, 0.3], [True, False, True], examples=3, thresholds=(0.0, 0.35, 0.5, 1.01))
    assert choose_threshold(table, max_wrong_rate=0.0) == 0.5


def test_support_is_the_likelihood_of_the_readers_reading_or_the_t5s_doubt():
    assert support(0.2, 0.99) == 0.2
    assert abs(support(0.01, 0.6) - 0.4) < 1e-9


def test_an_impossible_t5_reading_is_no_evidence_against_the_readers_disjunction_of_phrases():
    reader = parse("(pickup_red AND pickup_ball) OR (pickup_green AND pickup_box)")
    t5 = parse("pickup_box AND (pickup_red OR pickup_green) AND pickup_ball")  # a ball that is a box: fits nothing
    assert impossible_against(t5, reader, True, TWO) and support(0.02, 0.99, True) == 1.0
    assert not impossible_against(t5, reader, False, TWO)  # the request says no "or"
    assert not impossible_against(
        t5, parse("pickup_red AND (pickup_ball OR pickup_box)"), True, TWO
    )  # no OR of phrases
    assert not impossible_against(
        parse("pickup_green AND pickup_box"), reader, True, TWO
    )  # the T5's reading is possible
    assert not impossible_against(t5, parse("(pickup_red AND pickup_green) OR (pickup_ball AND pickup_box)"), True, TWO)


def test_an_attribute_exception_of_one_object_is_a_construction_the_reader_is_known_to_read():
    assert attribute_exception(parse("pickup_key AND NOT pickup_yellow"))
    assert attribute_exception(parse("pickup_ball AND NOT pickup_red AND NOT pickup_blue"))
    assert not attribute_exception(parse("NOT pickup_yellow"))  # nothing wanted, only excepted
    assert not attribute_exception(parse("pickup_red AND pickup_key"))  # nothing excepted
    assert not attribute_exception(parse("pickup_key AND NOT (pickup_red AND pickup_box)"))  # a phrase excepted
    assert not attribute_exception(parse("pickup_key OR NOT pickup_red"))


def test_plain_negations_and_disjunctions_of_whole_phrases_are_constructions_the_reader_is_known_to_read():
    assert plain_construction(parse("NOT pickup_yellow AND NOT pickup_ball"), "not yellow, not a ball", True, TWO)
    assert plain_construction(parse("NOT pickup_green"), "any colour but green", True, TWO)
    either = parse("pickup_ball OR (pickup_purple AND pickup_key)")
    assert plain_construction(either, "the purple key or any ball", True, TWO)
    assert not plain_construction(either, "the purple key or any ball", False, TWO)  # a word not read as written
    assert not plain_construction(either, "the purple key or ball", True, TWO)  # no determiner of its own after "or"
    assert not plain_construction(
        parse("pickup_red OR (pickup_purple AND pickup_key)"), "a red or a purple key", True, TWO
    )
    assert not plain_construction(parse("NOT (pickup_red AND pickup_box)"), "not the red box", True, TWO)  # a phrase
    borrowed = parse("(pickup_blue AND pickup_key) OR (pickup_red AND pickup_key)")
    assert not plain_construction(borrowed, "a red or a blue key", True, TWO)  # the first phrase borrows its noun


def test_a_word_written_as_the_reader_knows_it():
    from robotask.cli.models import load_translator

    r = load_translator("two").reader
    assert r.written_exactly("not yellow, not a ball") and r.written_exactly("I'd like the red key please")
    assert not r.written_exactly("the blur ball or the green one") and not r.written_exactly("a yelow key")


def test_likelihoods_are_probabilities_and_a_symbol_the_t5_cannot_write_scores_zero():
    tr = _tiny()
    texts = ["the red ball", "anything but a key", "either"]
    readings = [
        reading_symbols(parse("pickup_red AND pickup_ball"), False, TWO),
        reading_symbols(parse("NOT pickup_key"), False, TWO),
        reading_symbols(None, True, TWO),
    ]
    assert readings[2] == ["ANY"]
    scores = reading_likelihood(tr, texts, readings)
    assert all(0.0 < s <= 1.0 for s in scores)
    assert reading_likelihood(tr, ["the red ball"], [["pickup_red", "pickup_hat"]]) == [0.0]
    # one at a time or in a batch: the same scores (padding changes nothing)
    assert [round(s, 5) for s in scores] == [
        round(reading_likelihood(tr, [t], [r])[0], 5) for t, r in zip(texts, readings)
    ]


def test_the_likelihood_of_the_t5s_own_greedy_reading_is_at_most_its_confidence_under_the_rules():
    """The decoder's rules leave fewer choices, so each chosen symbol is at least as likely under them."""
    tr = _tiny()
    texts = ["the red ball", "a blue key or a box", "not the grey one"]
    for text, (symbols, confidence) in zip(texts, tr.decode(texts)):
        assert reading_likelihood(tr, [text], [symbols])[0] <= confidence + 1e-6


def test_without_a_calibrated_threshold_differing_readings_are_read_back():
    tr = _tiny()
    assert tr.agreement_threshold > 1
    out = tr.translate("a box that is not red")
    assert out.confirm or out.expression is None or not out.ok
