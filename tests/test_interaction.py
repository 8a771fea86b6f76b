import random

import numpy as np

from robotask.core.attributes import THREE, TWO
from robotask.core.attributes import ObjectDesc as O
from robotask.core.expr import parse
from robotask.core.loop.interaction import Interaction, ScriptedUser, SimulatedUser, describe_expression
from robotask.core.profile import Profile
from robotask.core.rules import RiskRule, ThesisRule
from robotask.core.spec import WorldSpec
from robotask.core.world import PickupEnv, PlacedObject, Scene
from tests.oracle import OracleValues, keyword_translate


def make(world, objects, agent=(3, 3), direction=3, strategy="q", answers=(), profile=None, user=None):
    env = PickupEnv(WorldSpec(world))
    scene = Scene(WorldSpec(world), tuple(PlacedObject(d, p) for d, p in objects), agent, direction)
    env.reset(options={"scene": scene})
    voc = env.voc
    loop = Interaction(
        env,
        OracleValues(env),
        keyword_translate(world),
        user or ScriptedUser(list(answers)),
        profile or Profile(voc),
        strategy,
        random.Random(0),
    )
    return env, loop


BALLS = [(O("ball", "red"), (1, 1)), (O("ball", "blue"), (5, 5)), (O("key", "green"), (5, 1))]


def test_unambiguous_instruction_acts_without_questions():
    _, loop = make("two", BALLS)
    out = loop.run("pick up the green key")
    assert out.status == "done" and out.picked == O("key", "green")
    assert out.questions == [] and out.wrong_pickups == 0 and 0 < out.steps <= 20


def test_identical_objects_are_not_ambiguous():
    _, loop = make("two", [(O("ball", "red"), (1, 1)), (O("ball", "red"), (5, 5))])
    out = loop.run("the ball")
    assert out.status == "done" and out.questions == []


def test_question_names_the_present_options():
    _, loop = make("two", BALLS, answers=["the blue one"])
    out = loop.run("pick up the ball")
    assert out.questions == ["Which colour would you like: red or blue?"]
    assert out.picked == O("ball", "blue") and out.expression == "pickup_blue AND pickup_ball"


def test_nothing_matches():
    _, loop = make("two", BALLS)
    out = loop.run("the purple key")
    assert out.status == "nothing-matches" and out.message == "I can't see a purple key here." and out.steps == 0


def test_answer_naming_no_candidate_is_asked_again_then_gives_up():
    _, loop = make("two", BALLS, answers=["yellow", "grey", "purple"])
    out = loop.run("the ball")
    assert out.status == "gave-up" and len(out.questions) == 3 and out.steps == 0
    _, loop = make("two", BALLS, answers=["yellow", "red"])
    assert loop.run("the ball").picked == O("ball", "red")


def test_no_answer_available():
    _, loop = make("two", BALLS)
    out = loop.run("the ball")
    assert out.status == "no-answer" and out.picked is None


def test_either_takes_the_nearest():
    _, loop = make("two", [(O("ball", "red"), (3, 2)), (O("ball", "blue"), (5, 5))], answers=["either"])
    assert loop.run("the ball").picked == O("ball", "red")


def test_confident_profile_picks_and_says_why():
    profile = Profile(TWO)
    profile.counts["colour"].update(blue=8, red=2)
    _, loop = make("two", BALLS, strategy="up+q", profile=profile)
    asked = []
    loop.user = type("U", (), {"answer": lambda self, q: asked.append(str(q)) or ""})()
    out = loop.run("the ball")
    assert out.picked == O("ball", "blue") and out.questions == []
    assert "you usually choose blue" in asked[0]


def test_rejection_drops_and_corrects():
    profile = Profile(TWO)
    profile.counts["colour"].update(blue=8, red=2)
    env, loop = make("two", BALLS, strategy="up+q", profile=profile, answers=["no, the red one"])
    out = loop.run("the ball")
    assert out.wrong_pickups == 1 and out.picked == O("ball", "red")
    assert any(o.desc == O("ball", "blue") for o in env.objects())  # the wrong one stayed in the world


def test_simulated_user_with_random_strategy():
    wanted = O("ball", "blue")
    voc = TWO
    for seed in range(4):
        env, loop = make("two", BALLS, strategy="r", user=SimulatedUser(wanted, voc))
        loop.rng = random.Random(seed)
        out = loop.run("the ball")
        assert out.picked == wanted and out.wrong_pickups in (0, 1)


def test_three_attribute_world_asks_until_one_is_left():
    objects = [
        (O("ball", "red", "metal"), (1, 1)),
        (O("ball", "red", "plastic"), (5, 5)),
        (O("ball", "blue", "metal"), (1, 5)),
    ]
    _, loop = make("three", objects, answers=["red", "plastic"])
    out = loop.run("the ball")
    assert len(out.questions) == 2 and out.picked == O("ball", "red", "plastic")


def test_describe_expression():
    assert describe_expression(parse("pickup_purple AND pickup_key"), TWO) == "a purple key"
    assert describe_expression(parse("pickup_metal"), THREE) == "a metal object"


def test_an_answer_that_does_not_narrow_is_asked_again():
    _, loop = make("two", BALLS, answers=["ball", "the ball", "a ball"])
    out = loop.run("the ball")
    assert out.status == "gave-up" and len(out.questions) == 3


def test_a_state_met_again_gets_the_best_action_not_yet_taken_there():
    from robotask.core.values import untried_best

    values = np.array([0.2, 0.5, 0.9, 0.1], dtype=np.float32)
    assert untried_best(values, set()) == 2
    assert untried_best(values, {2}) == 1
    assert untried_best(values, {2, 1, 0}) == 3
    assert untried_best(values, {0, 1, 2, 3}) == 2


# --- the risk rule in the loop: what is asked, what is counted, what is said ---------------------------------


def make_risk(objects, answers=(), profile=None, risk=0.05, strategy="up+q"):
    env, loop = make("two", objects, strategy=strategy, answers=answers, profile=profile)
    loop.rule = RiskRule(risk)
    loop.preferences = {c: loop.profile.posterior(c) for c in TWO.class_names}
    return env, loop


def test_risk_rule_asks_a_new_user_and_counts_what_was_answered():
    _, loop = make_risk(BALLS, answers=["blue"])
    out = loop.run("pick up the ball")
    assert out.questions == ["Which colour would you like: red or blue?"]
    assert out.picked == O("ball", "blue") and out.shown == ["type", "colour"] and out.confirmations == 0


def test_one_answer_is_not_a_habit():
    profile = Profile(TWO)
    profile.record(O("ball", "red"))
    _, loop = make_risk(BALLS, answers=["red"], profile=profile)
    out = loop.run("pick up the ball")
    assert out.questions, "after one answer the posterior is far from 1 - risk: it asks"


def test_a_clear_habit_picks_and_says_so_with_counts():
    profile = Profile(TWO)
    for _ in range(12):
        profile.record(O("ball", "red"))
    events = []
    _, loop = make_risk(BALLS, profile=profile)
    loop.on_event = events.append
    user = ScriptedUser([""])  # the person goes on: the pick stands
    loop.user = user
    out = loop.run("pick up the ball")
    # under the risk rule the pick is said, not asked about: no confirmation, and the colour it left open is
    # counted only once the person goes on without correcting it (the caller's part)
    assert out.questions == [] and out.picked == O("ball", "red") and out.confirmations == 0
    assert out.shown == ["type"] and out.announced == ["colour"]


def test_a_said_pick_can_be_corrected_and_the_thesis_rule_still_confirms():
    profile = Profile(TWO)
    for _ in range(12):
        profile.record(O("ball", "red"))
    _, loop = make_risk(BALLS, profile=profile)
    loop.user = ScriptedUser(["no, the blue one"])
    out = loop.run("pick up the ball")
    assert out.picked == O("ball", "blue") and out.wrong_pickups == 1 and out.confirmations == 0
    _, thesis = make("two", BALLS, strategy="up", profile=profile)
    thesis.user = ScriptedUser([""])
    out = thesis.run("pick up the ball")
    assert out.confirmations == 1 and out.announced is None


def test_either_counts_nothing_for_the_classes_it_left_open():
    _, loop = make_risk(BALLS, answers=["either"])
    out = loop.run("pick up the ball")
    assert out.status == "done" and out.picked is not None
    assert out.shown == ["type"], "the type was named; the colour was left open"


def test_thesis_rule_is_the_default_and_records_nothing_new():
    _, loop = make("two", BALLS, strategy="up+q", answers=["blue"])
    assert loop.rule == ThesisRule() and loop.rule.name == "thesis"
    out = loop.run("pick up the ball")
    assert out.picked == O("ball", "blue")


def test_pick_reason_claims_no_more_than_the_profile_shows():
    from robotask.core.loop.interaction import pick_reason

    cands = [O("ball", "red"), O("ball", "blue")]
    p = Profile(TWO)
    p.record(O("ball", "red"))
    probs = {c: p.posterior(c) for c in TWO.class_names}
    assert "you chose red last time" in pick_reason(cands[0], cands, p, probs, 0.6, "uniform", TWO)
    assert "usually" not in pick_reason(cands[0], cands, p, probs, 0.6, "uniform", TWO)
    for _ in range(6):
        p.record(O("ball", "red"))
    p.record(O("ball", "blue"))
    probs = {c: p.posterior(c) for c in TWO.class_names}
    assert "you usually choose red: 7 of 8 times" in pick_reason(cands[0], cands, p, probs, 0.9, "uniform", TWO)
    q = Profile(TWO)
    for colour in ("blue", "red", "red", "red", "red", "red", "green"):
        q.record(O("ball", colour))
    probs = {c: q.posterior(c) for c in TWO.class_names}
    reason = pick_reason(cands[1], cands, q, probs, 0.2, "uniform", TWO)
    assert "usually" not in reason and "a guess at blue" in reason  # 1 of 7 is no habit


def test_a_reading_that_left_words_out_is_read_back_naming_them():
    from robotask.core.language.model import Translation

    def translate(text):
        return Translation(text, parse("pickup_green AND pickup_key"), [], 1.0, confirm=True, unknown_words=["shelf"])

    asked = []
    user = type("U", (), {"answer": lambda self, q: asked.append(str(q)) or "yes"})()
    env, loop = make("two", BALLS, user=user)
    loop.translate = translate
    out = loop.run("the green key on the shelf")
    assert asked[0].startswith("I don't know the word 'shelf', so I left it out. You'd like a green key, right?")
    assert out.picked == O("key", "green") and out.confirmations == 1


# --- every verb through the one loop -------------------------------------------------------------------------------

from robotask.core.kinds import Status  # noqa: E402
from robotask.core.language.task import Place, Verb  # noqa: E402
from robotask.core.loop.interaction import NoUser  # noqa: E402
from robotask.core.loop.request import Part, Request  # noqa: E402

BALL, RED, BLUE = parse("pickup_ball"), parse("pickup_red"), parse("pickup_blue")
TWO_BOXES = [
    (O("ball", "red"), (1, 1)),
    (O("box", "green"), (5, 1)),
    (O("box", "blue"), (5, 5)),
    (O("ball", "blue"), (1, 5)),
]


def _facing(env):
    from robotask.core.dynamics import DIR_VEC

    x, y = env.agent_pos
    dx, dy = DIR_VEC[env.agent_dir]
    return env.grid.get(x + dx, y + dy)


def test_go_to_asks_like_a_pickup_and_carries_out_the_answer():
    env, loop = make("two", BALLS, answers=["blue"])
    out = loop.run("go to the ball", request=Request(Verb.GO_TO, Part(BALL)))
    assert out.questions == ["Which colour would you like: red or blue?"] and out.status == Status.DONE
    assert out.picked == O("ball", "blue") and out.message == "I went to the blue ball." and out.verb == "go to"
    assert env.carrying is None and (_facing(env).type, _facing(env).color) == ("ball", "blue")


def test_nobody_to_ask_takes_the_nearest_without_a_question():
    env, loop = make("two", [(O("ball", "red"), (3, 2)), (O("ball", "blue"), (5, 5))], user=NoUser())
    out = loop.run("go to the ball", request=Request(Verb.GO_TO, Part(BALL)))
    assert out.questions == [] and out.picked == O("ball", "red") and out.status == Status.DONE


def test_put_next_to_asks_about_the_anchor_and_names_it():
    env, loop = make("two", TWO_BOXES, answers=["green"])
    out = loop.run(
        "put the red ball next to the box",
        request=Request(Verb.PUT_NEXT_TO, Part(parse("pickup_red AND pickup_ball")), Part(parse("pickup_box"))),
    )
    assert out.questions == ["Next to which box: the green or the blue one?"]
    assert out.status == Status.DONE and out.message == "I put the red ball next to the green box."
    assert out.anchor == O("box", "green") and out.anchor_shown == ["type", "colour"]
    ball = next(o for o in env.objects() if o.desc == O("ball", "red"))
    assert abs(ball.pos[0] - 5) + abs(ball.pos[1] - 1) == 1  # beside the green box


def test_an_anchor_that_is_the_object_itself_is_refused_by_name():
    _, loop = make("two", TWO_BOXES)
    red_ball = parse("pickup_red AND pickup_ball")
    out = loop.run(
        "put the red ball next to the red ball", request=Request(Verb.PUT_NEXT_TO, Part(red_ball), Part(red_ball))
    )
    assert out.status == Status.SAME_OBJECT and "next to itself" in out.message and out.steps == 0


def test_drop_holding_nothing_is_said_and_counts_nothing():
    _, loop = make("two", BALLS)
    out = loop.run("drop it", request=Request(Verb.DROP, None))
    assert out.status == Status.NOTHING_CARRIED and out.picked is None and out.steps == 0


def test_what_is_held_is_kept_and_put_next_to_a_named_anchor():
    env, loop = make("two", TWO_BOXES, answers=["the blue box"])
    assert (
        loop.run("the red ball", request=Request(Verb.PICK_UP, Part(parse("pickup_red AND pickup_ball")))).status
        == "done"
    )
    out = loop.run("put it next to it", request=Request(Verb.PUT_NEXT_TO, None))
    assert out.questions[0].startswith("Next to which object?") and out.status == Status.DONE
    assert out.held == O("ball", "red") and out.picked is None and out.anchor == O("box", "blue")


def test_a_place_that_fits_nothing_asks_about_what_is_elsewhere():
    # the agent at (3, 3) facing left (direction 2): its left is the lower half (y > 3)
    objects = [(O("key", "red"), (1, 1)), (O("key", "blue"), (5, 1)), (O("box", "green"), (3, 5))]
    _, loop = make("two", objects, direction=2, answers=["blue"])
    out = loop.run("the key on your left", request=Request(Verb.PICK_UP, Part(parse("pickup_key"), Place.LEFT)))
    assert out.questions[0].startswith("I can't see a key on your left. Which colour")
    assert out.picked == O("key", "blue")


def test_a_place_with_nobody_to_ask_is_a_refusal_naming_it():
    objects = [(O("key", "red"), (1, 1)), (O("box", "green"), (3, 5))]
    _, loop = make("two", objects, direction=2, user=NoUser())
    out = loop.run("the key on your left", request=Request(Verb.PICK_UP, Part(parse("pickup_key"), Place.LEFT)))
    assert out.status == Status.NOTHING_IN_PLACE and "on your left" in out.message


def test_a_place_narrows_the_candidates_before_the_question():
    # facing left from (3, 3): the red ball (1, 1) is on the right, the blue (1, 5) and purple (5, 5) on the left
    objects = [(O("ball", "red"), (1, 1)), (O("ball", "blue"), (1, 5)), (O("ball", "purple"), (5, 5))]
    _, loop = make("two", objects, direction=2, answers=["purple"])
    out = loop.run("the ball on your left", request=Request(Verb.PICK_UP, Part(BALL, Place.LEFT)))
    assert out.questions == ["Which colour would you like: blue or purple?"] and out.picked == O("ball", "purple")


def test_identical_objects_in_a_place_need_no_question():
    objects = [(O("ball", "red"), (1, 4)), (O("ball", "red"), (5, 5)), (O("ball", "red"), (2, 1))]
    _, loop = make("two", objects, direction=2)
    out = loop.run("the ball on your left", request=Request(Verb.GO_TO, Part(BALL, Place.LEFT)))
    assert out.questions == [] and out.status == Status.DONE
