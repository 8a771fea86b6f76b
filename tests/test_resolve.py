from robotask.core.attributes import THREE, TWO
from robotask.core.attributes import ObjectDesc as O
from robotask.core.profile import Profile
from robotask.core.resolve import best_class, differing_classes, expected_questions, options, profile_choice


def test_differing_classes_and_options():
    cands = [O("ball", "red"), O("ball", "blue"), O("ball", "red")]
    assert differing_classes(cands, TWO) == ["colour"]
    assert options(cands, "colour", TWO) == ["red", "blue"]
    assert differing_classes([O("ball", "red"), O("ball", "red")], TWO) == []


def test_question_wording():
    assert TWO.attribute_class("colour").question(["red", "blue"]) == "Which colour would you like: red or blue?"
    assert (
        THREE.attribute_class("material").question(["metal", "plastic"])
        == "Which material would you like: metal or plastic?"
    )


def test_best_class_splits_best():
    # colour splits the four candidates into singletons; type leaves pairs
    cands = [
        O("ball", "red", "metal"),
        O("ball", "blue", "metal"),
        O("key", "green", "metal"),
        O("key", "red", "plastic"),
    ]
    p = Profile(THREE)
    assert best_class(cands, THREE, p) == "colour"
    assert expected_questions(cands, THREE, p) > 1.0
    # two candidates differing in type and material: one question either way, class order breaks the tie
    two = [O("ball", "red", "metal"), O("key", "red", "plastic")]
    assert best_class(two, THREE, p) == "type"
    assert expected_questions(two, THREE, p) == 1.0


def test_profile_choice_confident_and_not():
    p = Profile(TWO)
    p.counts["colour"].update(red=9, blue=1)
    cands = [O("ball", "red"), O("ball", "blue")]
    assert profile_choice(cands, TWO, p, confident_only=True) == ({"colour": "red"}, [])
    new = Profile(TWO)
    assert profile_choice(cands, TWO, new, confident_only=True) == ({}, ["colour"])
    assert profile_choice(cands, TWO, new, confident_only=False) == ({}, ["colour"])
