"""The public agent and BabyAI's own levels: verbs, places and blocked targets, judged by each level's verifier."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robotask.cli.app import app
from robotask.core.language.task import Place, Verb, read_task


def test_doctests():
    import doctest

    from robotask.core.language import task

    assert doctest.testmod(task).failed == 0


@pytest.mark.parametrize(
    "text, verb, place, obj, anchor",
    [
        ("go to the red ball", Verb.GO_TO, None, "the red ball", None),
        ("please walk over to a blue key", Verb.GO_TO, None, "a blue key", None),
        ("pick up the ball on your left", Verb.PICK_UP, Place.LEFT, "pick up the ball", None),
        ("Pick up a key behind you.", Verb.PICK_UP, Place.BEHIND, "Pick up a key", None),
        ("grab the box in front of you", Verb.PICK_UP, Place.FRONT, "grab the box", None),
        ("the nearest key", Verb.PICK_UP, Place.NEAREST, "the key", None),
        ("go to the ball to your right", Verb.GO_TO, Place.RIGHT, "the ball", None),
        ("put the yellow key next to the purple box", Verb.PUT_NEXT_TO, None, "the yellow key", "the purple box"),
        ("place the ball beside the green key", Verb.PUT_NEXT_TO, None, "the ball", "the green key"),
        ("drop it", Verb.DROP, None, "", None),
        ("put it down", Verb.DROP, None, "", None),
    ],
)
def test_verbs_and_places_are_read(text, verb, place, obj, anchor):
    task = read_task(text)
    assert (task.verb, task.place, task.object_text, task.anchor_text, task.refused) == (verb, place, obj, anchor, None)


@pytest.mark.parametrize(
    "text, verb",
    [
        ("toggle the box", "toggle"),
        ("open the red box", "open"),
        ("push the ball", "push"),
        ("throw the key", "throw"),
        ("look at the ball", "look at"),
        ("kick the blue box", "kick"),
    ],
)
def test_other_verbs_are_refused_by_name(text, verb):
    assert read_task(text).refused == verb


@pytest.fixture(scope="module")
def agent():
    from robotask.core.loop.agent import Agent

    return Agent.for_world("two")


def _play(agent, level: str, seed: int):
    from robotask.core.loop.babyai import play

    return play(agent, level, seed)


@pytest.mark.parametrize(
    "level", ["GoToLocal", "PickupLoc", "PutNextLocalS5N3", "GoToObjS4", "OneRoomS12", "PickupDist", "GoToRedBlueBall"]
)
def test_babyai_levels_succeed_by_their_own_verifier(agent, level):
    episodes = [_play(agent, level, seed) for seed in range(300, 310)]
    assert all(e.success for e in episodes), [(e.seed, e.mission, e.message) for e in episodes if not e.success]
    # never longer than the shortest path where the planner knows it
    assert all(e.steps == e.shortest for e in episodes if e.shortest is not None)


def test_an_episode_replays_in_the_level_itself(agent):
    import gymnasium as gym

    from robotask.core.loop.babyai import level_id

    ep = _play(agent, "PutNextLocal", 11)
    env = gym.make(level_id("PutNextLocal"))
    env.reset(seed=ep.seed)
    reward = 0.0
    for action in ep.actions:
        _, reward, terminated, truncated, _ = env.step(action)
    assert ep.success and reward > 0 and terminated


def test_a_blocked_target_is_cleared_then_taken(agent):
    # PickupDist seed 1052: the yellow object is boxed in by others; the agent moves one aside first
    ep = _play(agent, "PickupDist", 1052)
    assert ep.success and 4 in ep.actions  # it dropped something on the way


def test_places_follow_babyais_meaning(agent):
    import contextlib
    import io

    from robotask.core.loop.agent import Refusal
    from robotask.core.loop.babyai import make

    env = make("PickupLoc")
    with contextlib.redirect_stdout(io.StringIO()):
        env.reset(seed=3)
    base = env.unwrapped
    x0, y0, d = int(base.agent_pos[0]), int(base.agent_pos[1]), int(base.agent_dir)
    from robotask.core.dynamics import DIR_VEC

    behind = [
        (x, y)
        for x in range(base.width)
        for y in range(base.height)
        if (o := base.grid.get(x, y)) is not None
        and o.type != "wall"
        and (x - x0) * DIR_VEC[d][0] + (y - y0) * DIR_VEC[d][1] < 0
    ]
    plan = agent.start(env, "pick up the object behind you")
    if not behind:
        with pytest.raises(Refusal):
            plan.act()
        return
    while not plan.done:
        _, _, terminated, truncated, _ = env.step(plan.act())
        plan.observe(terminated, truncated)
    assert base.carrying is not None and tuple(base.carrying.init_pos) in behind


def test_babyai_command_and_its_json(tmp_path):
    out = tmp_path / "b.json"
    result = CliRunner().invoke(
        app, ["babyai", "GoToLocal", "PickupLoc", "--episodes", "3", "--seed", "9", "--json", str(out)]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert [r["level"] for r in data["levels"]] == ["BabyAI-GoToLocal-v0", "BabyAI-PickupLoc-v0"]
    assert {e["seed"] for e in data["episodes"]} == {9, 10, 11} and all(e["mission"] for e in data["episodes"])
    assert "GoToLocal" in result.output and "…" not in result.output


@pytest.mark.parametrize(
    "args, needle",
    [
        (["babyai", "GoToObjMaze", "--observe", "grid"], "--observe view"),
        (["babyai", "Nope"], "unknown"),
        (["babyai"], "at least one level"),
        (["babyai", "GoToLocal", "--all"], "not both"),
        (["babyai", "GoToLocal", "--strict"], "--strict goes with --all"),
        (["babyai", "--all", "--strict", "--one-room"], "not both"),
        (["babyai", "KeyCorridorS3R1", "--observe", "grid"], "square rooms"),
    ],
)
def test_babyai_refuses_what_it_cannot_play(args, needle):
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and needle in result.stderr, result.output


def _scene_env(objects, agent=(3, 3), direction=3):
    from robotask.core.attributes import ObjectDesc as O
    from robotask.core.spec import WorldSpec
    from robotask.core.world import PickupEnv, PlacedObject, Scene

    env = PickupEnv(WorldSpec("two"))
    env.reset(
        options={"scene": Scene(WorldSpec("two"), tuple(PlacedObject(O(*d), p) for d, p in objects), agent, direction)}
    )
    return env


@pytest.mark.parametrize(
    "text, wanted",
    [
        ("the ball next to the green box", (1, 1)),  # the red ball at (1, 1) has the green box below it
        ("the rightmost ball", (5, 4)),
        ("the leftmost ball", (1, 1)),
        ("the ball at the bottom", (3, 5)),
        ("the ball at the top", (1, 1)),
        ("the key in the corner", (5, 5)),
        ("the farthest ball", {(1, 1), (5, 4)}),  # from (3, 3) facing up: (3, 5) takes 4 actions, the others 5 each
        ("the nearest ball", (3, 5)),
    ],
)
def test_places_relative_to_objects_and_to_the_picture(agent, text, wanted):
    from robotask.core.loop.agent import perform

    objects = [
        (("ball", "red"), (1, 1)),
        (("box", "green"), (1, 2)),
        (("ball", "blue"), (5, 4)),
        (("ball", "red"), (3, 5)),
        (("key", "grey"), (5, 5)),
        (("key", "grey"), (2, 3)),
    ]
    env = _scene_env(objects)
    plan = agent.start(env, text)
    before = {tuple(o.pos) for o in env.objects()}
    assert perform(plan, env).status == "done"
    gone = before - {tuple(o.pos) for o in env.objects()}
    assert len(gone) == 1 and gone <= (wanted if isinstance(wanted, set) else {wanted}), (text, gone)


def test_a_place_that_fits_nothing_is_said(agent):
    from robotask.core.loop.agent import perform

    env = _scene_env([(("ball", "red"), (1, 1)), (("box", "green"), (5, 5))])
    outcome = perform(agent.start(env, "the ball next to the green box"), env)
    assert outcome.status == "nothing-in-place" and "next to a green box" in outcome.message


@pytest.mark.parametrize(
    "answer, picked",
    [
        ("the left one", "red"),
        ("the right one", "blue"),
        ("the one on the left", "red"),
        ("the one on the right", "blue"),
        ("the one nearest you", "blue"),
        ("the one on your right", "red"),
    ],
)
def test_answers_by_place_in_a_clarifying_exchange(tmp_path, answer, picked):
    # seed 25: a red ball at column 2 and a blue ball at column 4 of row 1; the agent at column 4, row 3, facing down
    result = CliRunner().invoke(
        app,
        [
            "say",
            "pick up the ball",
            "--user",
            "pat",
            "--seed",
            "25",
            "--answer",
            answer,
            "--profiles-dir",
            str(tmp_path),
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout.strip().splitlines()[-1])
    assert record["picked"]["colour"] == picked and record["questions"] == ["Which colour would you like: red or blue?"]


def test_next_action_from_a_grid_and_a_pose(agent):
    """The same first action as a plan in the environment, from the grid and the pose alone."""
    import contextlib
    import io

    from robotask.core.loop.babyai import make

    env = make("GoToLocal")
    with contextlib.redirect_stdout(io.StringIO()):
        obs, _ = env.reset(seed=5)
    base = env.unwrapped
    pose = (int(base.agent_pos[0]), int(base.agent_pos[1]), int(base.agent_dir))
    first = agent.start(env, obs["mission"]).act()
    assert agent.next_action(base.grid, pose, obs["mission"], base.max_steps) == first


@pytest.mark.parametrize(
    "text, verb, place, obj",
    [
        ("the green box right in front of you", "pick up", "in front of you", "the green box"),
        ("the key just behind you", "pick up", "behind you", "the key"),
        ("move next to the red ball", "go to", None, "the red ball"),
        ("go stand by the grey box", "go to", None, "the grey box"),
        ("drop what you're holding", "drop", None, ""),
        ("drop it now", "drop", None, ""),
        ("move the grey key next to the ball", "put next to", None, "the grey key"),
        ("go near to the blue key", "go to", None, "the blue key"),
        ("walk near the box", "go to", None, "the box"),
        ("set it down", "drop", None, ""),
        ("you can drop it now", "drop", None, ""),
        ("lay the key down", "drop", None, ""),
        ("drop the thing you're carrying", "drop", None, ""),
        ("go ahead and release what you have", "drop", None, ""),
        ("drop it pls", "drop", None, ""),
        ("goto the red ball", "go to", None, "the red ball"),  # a verb typed fast is never lost to a pickup
        ("go too the key", "go to", None, "the key"),
        ("the green box behind u", "pick up", "behind you", "the green box"),
        ("the ball on ur left", "pick up", "on your left", "the ball"),
        ("head for the purple key", "go to", None, "the purple key"),
        ("make your way to the box", "go to", None, "the box"),
        ("grab the grey key and put it next to the ball", "put next to", None, "the grey key"),
        ("put the red ball nxt to the key", "put next to", None, "the red ball"),
        ("pur the key next to the ball", "put next to", None, "the key"),  # a verb one letter off
        ("please dorp it", "drop", None, ""),
        ("wlak to the red box", "go to", None, "the red box"),
        ("got to the blue ball", "go to", None, "the blue ball"),
        ("go tot he key", "go to", None, "the key"),
        ("the ball infront of you", "pick up", "in front of you", "the ball"),
        ("come and get the ball", "pick up", None, "come and get the ball"),  # a word of its own: no typo of "move"
        ("the grey key right next to the blue box", "pick up", "next to", "the grey key"),  # "right" stresses the place
        ("put the red ball just beside the box", "put next to", None, "the red ball"),
        ("go on over to the grey key", "go to", None, "the grey key"),  # particles between the verb and "to"
        ("hurry straight over to the ball", "go to", None, "the ball"),
        ("just let it go", "drop", None, ""),
        ("the key furthest to the left", "pick up", "the leftmost", "the key"),
        ("the box on the far right", "pick up", "the rightmost", "the box"),
    ],
)
def test_more_ways_to_say_verbs_and_places(text, verb, place, obj):
    from robotask.core.language.task import read_task

    task = read_task(text)
    assert (task.verb.value, None if task.place is None else task.place.value, task.object_text) == (verb, place, obj)


def test_two_places_in_one_request_are_refused_never_one_dropped():
    from robotask.cli.models import load_translator

    tr = load_translator("two").translate("the ball on your left or the box on your right")
    assert not tr.ok and tr.error_kind == "unsupported_relation" and "on your right" in tr.error


# --- from what it sees: the policy driven by observations alone -------------------------------------------------


def _observed(obs: dict) -> dict:
    """Only what a BabyAI agent is given, copied: no environment, no grid."""
    return {"image": obs["image"].copy(), "direction": int(obs["direction"]), "mission": str(obs["mission"])}


@pytest.mark.parametrize("level", ["GoToLocal", "PickupLoc", "PutNextLocalS5N3", "OneRoomS12", "PickupDist"])
def test_the_policy_plays_from_observations_alone(agent, level):
    import contextlib
    import io

    from robotask.core.loop.babyai import make

    env = make(level)
    for seed in range(400, 406):
        with contextlib.redirect_stdout(io.StringIO()):
            obs, _ = env.reset(seed=seed)
        policy = agent.policy()
        policy.reset(_observed(obs))
        reward, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.act(_observed(obs)))
            done = terminated or truncated
        assert reward > 0, (level, seed, obs["mission"])


def test_babyai_from_views_and_from_the_grid_in_one_json(tmp_path):
    for observe in ("view", "grid"):
        out = tmp_path / f"{observe}.json"
        args = ["babyai", "OneRoomS8", "--episodes", "3", "--seed", "5", "--observe", observe, "--json", str(out)]
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, result.output
        data = json.loads(out.read_text())
        assert data["levels"][0]["observe"] == observe and {e["observe"] for e in data["episodes"]} == {observe}
        assert data["levels"][0]["success"] == 1.0
        assert ("own views" if observe == "view" else "whole") in " ".join(result.output.split())


@pytest.mark.parametrize(
    "obs, needle",
    [
        ({"image": np.zeros((7, 7)), "direction": 0, "mission": "go to the ball"}, "7x7x3"),
        ({"image": np.zeros((7, 7, 3), dtype=np.uint8), "mission": "go to the ball"}, "no 'direction'"),
        (
            {"image": np.full((7, 7, 3), 42, dtype=np.uint8), "direction": 0, "mission": "go to the ball"},
            "unknown object indices [42]",
        ),
        ({"image": np.zeros((7, 7, 3), dtype=np.uint8), "direction": 7, "mission": "go to the ball"}, "not 0-3"),
        ("go to the ball", "is a dict"),
    ],
)
def test_a_wrong_observation_is_refused_naming_what_is_wrong(agent, obs, needle):
    from robotask.core.loop.seen import ObservationError

    with pytest.raises(ObservationError) as err:
        agent.policy().reset(obs)
    assert needle in str(err.value)


def test_episodes_in_worker_processes_are_the_episodes_of_one_process(agent):
    """--jobs: every episode depends on its level and seed alone, so spreading them over processes changes nothing
    but the times of decisions."""
    from functools import partial

    from robotask.core.loop.agent import Agent
    from robotask.core.loop.babyai import run

    levels, seen = ["GoToLocal", "PickupLoc"], []
    one = run(agent, levels, 12, 40, observe="view")
    two = run(None, levels, 12, 40, lambda level, ep: seen.append(ep.seed), "view", 2, partial(Agent.for_world, "two"))
    assert list(one) == list(two) and sorted(seen) == sorted(e.seed for eps in one.values() for e in eps)
    for level in one:
        for a, b in zip(one[level], two[level], strict=True):
            a.decision_ms = b.decision_ms = []
            assert a == b


def test_jobs_must_be_a_positive_number_of_processes():
    out = CliRunner().invoke(app, ["babyai", "GoToLocal", "--jobs", "0"])
    assert out.exit_code == 2 and "--jobs" in out.output
