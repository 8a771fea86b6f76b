"""The rule-based reader: operators in everyday speech, what the robot cannot do, harmless and unknown words; and the
frozen outside set as a regression floor."""

from __future__ import annotations

import pytest

from robotask.core.attributes import vocabulary
from robotask.core.expr import parse
from robotask.core.language.lexicon import WordChecker
from robotask.core.language.outside import load, truth
from robotask.core.language.reader import Reader


def reader(world: str) -> Reader:
    words = WordChecker(vocabulary(world))
    return Reader(vocabulary(world), words.known, words.foreign)


@pytest.mark.parametrize(
    "text, meaning",
    [
        ("I really do not want any purple key", "NOT (pickup_purple AND pickup_key)"),
        ("no boxes at all", "NOT pickup_box"),
        ("whatever you like except green", "NOT pickup_green"),
        ("a key that is neither red nor grey", "pickup_key AND NOT pickup_red AND NOT pickup_grey"),
        ("the yellow box, not the yellow ball", "pickup_yellow AND pickup_box"),
        ("any box but not a blue one", "pickup_box AND NOT pickup_blue"),
        ("all except the balls", None),  # "all" here is not two objects, the reading must be NOT ball
    ],
)
def test_negation_scopes_over_the_whole_noun_phrase(text, meaning):
    r = reader("two").read(text)
    if meaning is None:
        assert r.error_kind is None and truth("two", r.expression) == truth("two", parse("NOT pickup_ball"))
        return
    assert r.error_kind is None, r
    assert truth("two", r.expression) == truth("two", parse(meaning)), r.expression


@pytest.mark.parametrize(
    "text, meaning",
    [
        ("a grey key or else a purple box", "(pickup_grey AND pickup_key) OR (pickup_purple AND pickup_box)"),
        ("the purple ball or the grey one", "pickup_ball AND (pickup_purple OR pickup_grey)"),
        ("a blue or a green one", "pickup_blue OR pickup_green"),
        ("keys or balls", "pickup_key OR pickup_ball"),
        ("a red, green or yellow ball", "pickup_ball AND (pickup_red OR pickup_green OR pickup_yellow)"),
    ],
)
def test_a_disjunction_of_noun_phrases_is_the_or_of_the_whole_phrases(text, meaning):
    r = reader("two").read(text)
    assert truth("two", r.expression) == truth("two", parse(meaning)), r.expression
    assert r.operators


@pytest.mark.parametrize(
    "text, kind, word",
    [
        ("the box to the left of the key", "unsupported_relation", "left"),
        ("bring the one you brought before", "unsupported_history", "before"),
        ("the red box and the green ball", "two_objects", "and"),
        ("toss me the ball", "unsupported_verb", "toss"),
        ("the orange key", "unknown_word", "orange"),
        ("fetch the red spoon", "unknown_word", "spoon"),
        ("good morning", "unknown_word", None),
        ("12 34", "not_an_instruction", None),
        ("none of them", "none_wanted", None),
    ],
)
def test_what_the_robot_cannot_do_is_named(text, kind, word):
    r = reader("two").read(text)
    assert r.error_kind == kind, r
    if word:
        assert word in r.words


@pytest.mark.parametrize(
    "text, kind, word",
    [
        ("squeeze the yellow ball", "unsupported_verb", "squeeze"),  # an unknown word where the verb stands
        ("could you polish the red key", "unsupported_verb", "polish"),
        ("please wipe it", "unsupported_verb", "wipe"),
        ("the lightest of the boxes", "unsupported_relation", "lightest"),  # a superlative
        ("the oldest key", "unsupported_relation", "oldest"),
        ("a ball heavier than the box", "unsupported_relation", "heavier"),  # a comparison
        ("the handle of the box", "unknown_word", "handle"),  # what is picked out of the phrase after "of"
        ("the ball with stripes", "unknown_word", "stripes"),
        ("the ball you dropped", "unsupported_history", "dropped"),  # which object, by what happened to it
        ("the box that was moved", "unsupported_history", "moved"),
        ("not that one", "unsupported_history", "that one"),  # an exception pointing at an earlier object
        ("where is the key", "not_an_instruction", None),  # a question
        ("never mind", "not_an_instruction", None),  # nothing wanted: not "I don't mind"
        ("cheers, that's everything", "not_an_instruction", None),  # the end of the conversation, not "anything"
        ("one more key", "unsupported_history", "one more"),
        ("the key beneath the box", "unsupported_relation", "beneath"),
    ],
)
def test_an_unknown_word_is_never_read_past_where_its_place_says_what_it_does(text, kind, word):
    r = reader("two").read(text)
    assert r.error_kind == kind, r
    if word:
        assert word in r.words, r


@pytest.mark.parametrize(
    "text, meaning",
    [
        ("hmm the red ball", "pickup_red AND pickup_ball"),  # an interjection is no verb
        ("right then, the blue ball", "pickup_blue AND pickup_ball"),  # nor a place
        ("whatever ball you like", "pickup_ball"),  # a choice, not a history
        ("the yellow key I guess", "pickup_yellow AND pickup_key"),
        ("red or grey, I'm not fussed", "pickup_red OR pickup_grey"),  # said of the speaker, not of the object
        ("let me have the green box", "pickup_green AND pickup_box"),
        ("snag me a blue key", "pickup_blue AND pickup_key"),
        ("a green ball would make me happy", "pickup_green AND pickup_ball"),  # wanting, said as what it would do
        ("a purple box would hit the spot", "pickup_purple AND pickup_box"),
        ("if it's no trouble, the grey key", "pickup_grey AND pickup_key"),  # a courtesy: its "no" negates nothing
        ("the red ball, no rush", "pickup_red AND pickup_ball"),
        ("if there's a purple key, get me that", "pickup_purple AND pickup_key"),  # the condition names the object
        ("i hate the red box", "NOT (pickup_red AND pickup_box)"),  # a verb of disliking negates its phrase
    ],
)
def test_words_around_the_object_that_do_not_change_it(text, meaning):
    r = reader("two").read(text)
    assert r.error_kind is None and not r.skipped, r
    assert truth("two", r.expression) == truth("two", parse(meaning)), r.expression


@pytest.mark.parametrize(
    "text",
    [
        "I would prefer the red key",
        "maybe the red key",
        "my favourite is the red key",
        "honestly, the red key",
        "the red key, cheers",
    ],
)
def test_harmless_english_words_are_not_a_reason_to_reject(text):
    r = reader("two").read(text)
    assert r.error_kind is None and truth("two", r.expression) == truth("two", parse("pickup_red AND pickup_key"))


@pytest.mark.parametrize("text", ["whichever", "I don't mind", "it doesn't matter", "either is fine", "any of them"])
def test_no_preference_answers(text):
    assert reader("two").read(text).no_preference


@pytest.mark.parametrize(
    "text, skipped, meaning",
    [
        (
            "the yellow key on the shelf",
            "shelf",
            "pickup_yellow AND pickup_key",
        ),  # a phrase of its own after the object
        ("a blue ball on the table", "table", "pickup_blue AND pickup_ball"),
        ("the green box, the one from the garden", "garden", "pickup_green AND pickup_box"),
        ("a grey key in a hurry", "hurry", "pickup_grey AND pickup_key"),
        ("an ugly purple box", "ugly", "pickup_purple AND pickup_box"),  # an adjective before a noun of this world
        ("the dusty key", "dusty", "pickup_key"),
        ("the purple ball, my friend", "friend", "pickup_purple AND pickup_ball"),
    ],
)
def test_unknown_ordinary_words_that_leave_the_object_named_are_left_out_and_named(text, skipped, meaning):
    r = reader("two").read(text)
    assert r.error_kind is None and r.skipped == [skipped], r
    assert truth("two", r.expression) == truth("two", parse(meaning)), r.expression


@pytest.mark.parametrize(
    "text, word",
    [
        ("a red lamp", "lamp"),  # the object itself is unknown: never read as "something red"
        ("a purple lamp, please", "lamp"),
        ("the yellow sock, thanks", "sock"),
        ("get the box with the blue lid", "lid"),  # the attribute belongs to the unknown noun
        ("fetch the umbrella", "umbrella"),
        ("a velvet box", None),  # an adjective: left out (below), but a colour or material of another world is refused
        ("a silver key", "silver"),
        ("the gr ball", "gr"),  # a clipping of green or grey: never left out
        ("grab the flimsy one", "flimsy"),  # left out, nothing of the object would be left
    ],
)
def test_unknown_words_that_name_the_object_or_an_attribute_are_refused(text, word):
    r = reader("two").read(text)
    if word is None:
        assert r.error_kind is None and r.skipped == ["velvet"], r
        return
    assert r.error_kind == "unknown_word" and word in r.words, r


@pytest.mark.parametrize(
    "text, meaning",
    [
        ("we could use a blue key", "pickup_blue AND pickup_key"),  # "could use": wanting, not a verb
        ("I can really use the grey box", "pickup_grey AND pickup_box"),
        ("the red ball right away", "pickup_red AND pickup_ball"),  # "right away" is no place
        ("I'm after the green key", "pickup_green AND pickup_key"),  # an auxiliary is no unknown word
        ("right, a purple box", "pickup_purple AND pickup_box"),  # an opening "right," is no place
        ("the ball thats yellow", "pickup_yellow AND pickup_ball"),  # a contraction without its apostrophe
        ("only grey keys", "pickup_grey AND pickup_key"),  # an adverb is no unknown word
        ("the blue box, thanks a bunch", "pickup_blue AND pickup_box"),  # thanks with a measure
    ],
)
def test_set_phrases_of_wanting_and_time(text, meaning):
    r = reader("two").read(text)
    assert r.error_kind is None and not r.skipped, r
    assert truth("two", r.expression) == truth("two", parse(meaning)), r.expression


@pytest.mark.parametrize(
    "text, meaning",
    [
        ("the green key, sorry, the green box", "pickup_green AND pickup_box"),  # what follows the repair replaces it
        ("a yellow ball, no wait, a grey ball", "pickup_grey AND pickup_ball"),
        ("the red box, no, the red key", "pickup_red AND pickup_key"),
        ("the blue key, I mean the purple one", "pickup_purple AND pickup_key"),  # "one": the type said before
        ("the ball - actually make that the box", "pickup_box"),
        ("sorry, I meant the grey key", "pickup_grey AND pickup_key"),  # nothing before it: nothing repaired
        ("the yellow box, sorry", "pickup_yellow AND pickup_box"),  # nothing after it: nothing repaired
        ("I actually want the green ball", "pickup_green AND pickup_ball"),  # not after a pause: no repair
    ],
)
def test_a_self_correction_replaces_what_it_corrects(text, meaning):
    r = reader("two").read(text)
    assert r.error_kind is None, r
    assert truth("two", r.expression) == truth("two", parse(meaning)), r.expression


@pytest.mark.parametrize(
    "text, meaning",
    [
        ("avoid the yellow key", "NOT (pickup_yellow AND pickup_key)"),  # a verb of avoiding is a negation
        ("skip the balls", "NOT pickup_ball"),
        ("steer clear of anything purple", "NOT pickup_purple"),
        ("ignore the red box, fetch the red key", "pickup_red AND pickup_key"),
        ("the grey ball is not what I want", "NOT (pickup_grey AND pickup_ball)"),  # a negated predicate
        ("the blue keys are not the ones", "NOT (pickup_blue AND pickup_key)"),
        ("I don't want the green box today", "NOT (pickup_green AND pickup_box)"),  # "today" is no history
    ],
)
def test_verbs_of_avoiding_and_negated_predicates_negate_the_phrase(text, meaning):
    r = reader("two").read(text)
    assert r.error_kind is None, r
    assert truth("two", r.expression) == truth("two", parse(meaning)), r.expression


@pytest.mark.parametrize(
    "text",
    [
        "you decide",
        "up to you",
        "your choice",
        "it's your call",
        "I'm easy",
        "I'm not particular",
        "you pick for me",
        "you may select",
        "it makes no difference",
        "all the same to me",
    ],
)
def test_handing_the_choice_over_is_no_preference(text):
    r = reader("two").read(text)
    assert r.no_preference and r.error_kind is None, r


def test_handing_the_choice_over_does_not_swallow_a_request():
    r = reader("two").read("you pick the yellow ball")
    assert truth("two", r.expression) == truth("two", parse("pickup_yellow AND pickup_ball")), r


def test_left_out_words_are_read_back_never_acted_on():
    from robotask.cli.models import load_translator

    tr = load_translator("two").translate("the yellow key on the shelf")
    assert tr.ok and tr.confirm and tr.unknown_words == ["shelf"]
    assert tr.as_json()["left_out"] == ["shelf"]
    assert truth("two", tr.expression) == truth("two", parse("pickup_yellow AND pickup_key"))
    plain = load_translator("two").translate("the yellow key")
    assert plain.ok and not plain.confirm and not plain.unknown_words


@pytest.mark.parametrize(
    "text, meaning",
    [
        ("the yellow key for my brother", "pickup_yellow AND pickup_key"),  # whom it is for: not which object
        ("a red ball for your sister, please", "pickup_red AND pickup_ball"),
        ("any old box", "pickup_box"),  # "any old": any
        ("just any old thing", None),
    ],
)
def test_whom_it_is_for_and_any_old_do_not_change_the_object(text, meaning):
    r = reader("two").read(text)
    assert r.error_kind is None and not r.skipped, r
    if meaning is None:
        assert r.no_preference
    else:
        assert truth("two", r.expression) == truth("two", parse(meaning)), r.expression


def test_a_real_word_is_not_a_typo_of_an_attribute():
    assert reader("two").read("the red bell").error_kind == "unknown_word"
    assert reader("two").read("the red bal").expression is not None


# --- the frozen outside set: a floor that a change may not lower --------------------------------------------------


@pytest.fixture(scope="module")
def judged():
    from robotask.cli.models import load_translator
    from robotask.core.language.outside import judge

    results, counts = judge({w: load_translator(w) for w in ("two", "three")})
    return results, counts


def test_outside_set_is_frozen_and_large_enough():
    lines = load()
    assert len(lines) >= 817 and {line.world for line in lines} == {"two", "three"}
    assert set(range(1, 19)) <= {line.batch for line in lines}
    assert {"place", "go_to", "put_next", "drop"} <= {line.category for line in lines}
    assert len({line.category for line in lines}) >= 10


KNOWN_REFUSALS = {
    "a purple box, the sooner the better",  # batch 11: "better" stands where a noun would
}
"""The answerable lines the shipped translators refuse (a floor, not a target: a refusal of any other line, or any
line acted on wrongly, fails). The last ones ("a green ball would make me happy", "any old key", "okay robot, the
green ball this time", "I could use a green box right now", "surprise me", and batch 9's three ways to say drop) are
now read back or understood."""


def test_outside_set_regression_floor(judged):
    """Every line right at once or after a read-back but the known refusals, none acted on wrongly, read-backs
    rare."""
    results, _ = judged
    verdicts = [v for _, _, v in results]
    n = len(verdicts)
    right = verdicts.count("right") + verdicts.count("confirmed")
    refused = {line.text for line, _, v in results if v == "refused"}
    assert refused <= KNOWN_REFUSALS, f"refused: {sorted(refused - KNOWN_REFUSALS)}"
    assert right >= n - len(KNOWN_REFUSALS) and n >= 817, f"right {right} of {n}"
    assert verdicts.count("confidently wrong") == 0
    assert verdicts.count("silently dropped") == 0
    assert verdicts.count("confirmed") <= 0.03 * n, "read-backs must stay rare"


def test_most_requests_are_understood_at_once(judged):
    """Acted on with the right meaning and no read-back: at least 95 % of the answerable lines."""
    results, _ = judged
    answerable = [v for line, _, v in results if not line.meaning.startswith("!")]
    assert answerable.count("right") >= 0.95 * len(answerable), f"{answerable.count('right')} of {len(answerable)}"


def test_plain_requests_are_rarely_confirmed(judged):
    _, counts = judged
    plain = counts["paraphrase"]
    assert plain["confirmed"] <= 0.03 * sum(plain.values())


@pytest.mark.parametrize(
    "world, text, meaning",
    [
        ("two", "the non-red ball", "pickup_ball AND NOT pickup_red"),
        ("two", "a nongreen box please", "pickup_box AND NOT pickup_green"),
        ("three", "something non-metal", "NOT pickup_metal"),
        ("two", "if there is a red ball pick it up", "pickup_red AND pickup_ball"),
        ("two", "pick it up if there is a purple key", "pickup_purple AND pickup_key"),
        ("three", "if a metal box is there, fetch it", "pickup_metal AND pickup_box"),
        ("two", "if there is a red ball, pick up the blue key", "pickup_blue AND pickup_key"),
        ("two", "anything except keys and balls", "pickup_box"),
        ("two", "any key but the yellow one", "pickup_key AND NOT pickup_yellow"),
        ("two", "a key that is anything but grey", "pickup_key AND NOT pickup_grey"),
        ("two", "a ball, blue or green", "pickup_ball AND (pickup_blue OR pickup_green)"),
        ("two", "a box that is either red or grey", "pickup_box AND (pickup_red OR pickup_grey)"),
        ("three", "a key made of metal or plastic", "pickup_key"),
        ("two", "a yellow ball or key", "pickup_yellow AND (pickup_ball OR pickup_key)"),
        ("two", "a yellow ball or a key", "(pickup_yellow AND pickup_ball) OR pickup_key"),
        ("two", "not the ball that is blue", "NOT (pickup_blue AND pickup_ball)"),
        ("three", "the thing that is red and metal or a key", "(pickup_red AND pickup_metal) OR pickup_key"),
        ("three", "anything, just not the thing that is just red and metal", "NOT (pickup_red AND pickup_metal)"),
    ],
)
def test_the_whole_grammar(world, text, meaning):
    """Negation inside a phrase ("non-"), conditions that name the object, exception lists, attribute lists after
    a comma or a relative clause, and a type after "or" that shares the attributes before it."""
    r = reader(world).read(text)
    assert r.error_kind is None, r
    assert truth(world, r.expression) == truth(world, parse(meaning)), r.expression


@pytest.mark.parametrize(
    "text, word, form",
    [("pick up the red bx", "bx", "box"), ("the purp ball", "purp", "purple"), ("a yel key", "yel", "yellow")],
)
def test_a_clipped_word_is_read_as_the_one_word_it_may_be_and_asked_about(text, word, form):
    r = reader("two").read(text)
    assert r.error_kind is None and r.guessed == {word: form}
    assert reader("two").read("the bl ball").error_kind == "unknown_word"  # ball or blue: not guessed
    assert reader("two").read("pick up the hammer").error_kind == "unknown_word"


def test_a_word_two_letters_off_one_attribute_word_is_guessed_and_asked_about():
    r = reader("three").read("the metle ball")
    assert r.error_kind is None and r.guessed == {"metle": "metal"}, r
    assert reader("two").read("the metle ball").error_kind == "unknown_word"  # no metal in this world
    assert reader("two").read("the brwon key").error_kind == "unknown_word"  # the wider world's colour: no guess
    assert not reader("two").read("I need the red key quite urgently").skipped  # an adverb, said of the asking


def test_a_courtesy_is_left_out_of_the_t5s_reading_too():
    from robotask.cli.models import load_translator

    tr = load_translator("two").translate("if it's no trouble, the grey key")
    assert tr.ok and not tr.confirm and str(tr.expression) == "pickup_grey AND pickup_key", tr


def test_a_clipped_word_is_read_back_never_acted_on():
    from robotask.cli.models import load_translator

    tr = load_translator("two").translate("pick up the red bx")
    assert tr.ok and tr.confirm and truth("two", tr.expression) == truth("two", parse("pickup_red AND pickup_box"))
