"""Doors, keys, rooms and sequences: BabyAI's grammar of missions, doors in the map of what the agent has seen, and
the observation policy on levels beyond one room (the shipped models, from the agent's views only)."""

from __future__ import annotations

import contextlib
import doctest
import io

import numpy as np
import pytest

from robotask.core.attributes import ObjectDesc
from robotask.core.language import mission
from robotask.core.language.mission import DoorClause, clauses, door_clause
from robotask.core.language.task import Place, Verb, read_task
from robotask.core.loop.seen import ObservationError, SeenMap


@pytest.fixture(scope="module")
def agent():
    from robotask.core.loop.agent import Agent

    return Agent.for_world("two")


def test_doctests():
    assert doctest.testmod(mission).failed == 0


@pytest.mark.parametrize(
    "text, parts",
    [
        ("open the red door, then open the blue door", ["open the red door", "open the blue door"]),
        ("open the red door after you open the blue door", ["open the blue door", "open the red door"]),
        ("go to the red ball and pick up a green key", ["go to the red ball", "pick up a green key"]),
        (
            "pick up a box and go to the door, then put the ball next to a key and open a door",
            ["pick up a box", "go to the door", "put the ball next to a key", "open a door"],
        ),
        (
            "go to a key after you pick up the ball and put a box next to the grey key",
            ["pick up the ball", "put a box next to the grey key", "go to a key"],
        ),
        ("pick up the red key and put it next to the box", ["pick up the red key and put it next to the box"]),
        ("pick up the ball", ["pick up the ball"]),
    ],
)
def test_missions_are_read_in_the_order_they_are_done(text, parts):
    assert clauses(text) == parts


@pytest.mark.parametrize(
    "text, verb, colour, place",
    [
        ("open the red door", Verb.OPEN, "red", None),
        ("open a door", Verb.OPEN, None, None),
        ("go to the grey door", Verb.GO_TO, "grey", None),
        ("open the door on your right", Verb.OPEN, None, Place.RIGHT),
        ("go to a purple door behind you", Verb.GO_TO, "purple", Place.BEHIND),
    ],
)
def test_door_clauses_are_read_by_colour_and_place(text, verb, colour, place):
    found = door_clause(text)
    assert found is not None and (found.verb, found.colour, found.place) == (verb, colour, place)


@pytest.mark.parametrize("text", ["open the red box", "go to the red ball", "open the door next to the box"])
def test_what_is_not_a_door_clause_is_left_to_the_reader(text):
    assert door_clause(text) is None


def _view(cells: dict[tuple[int, int], tuple[int, int, int]], carrying: tuple[int, int, int] | None = None) -> dict:
    """A 7x7 view of floor with ``cells`` (view x, view y) -> (object, colour, state); the agent at (3, 6)."""
    image = np.zeros((7, 7, 3), dtype=np.uint8)
    image[..., 0] = 1  # empty floor everywhere
    for (vx, vy), cell in cells.items():
        image[vx, vy] = cell
    if carrying is not None:
        image[3, 6] = carrying
    return {"image": image, "direction": 3, "mission": "open the red door"}


def _seen(obs: dict) -> SeenMap:
    from robotask.core.attributes import vocabulary

    seen = SeenMap(vocabulary("two"))
    seen.reset(obs)
    return seen


def test_a_closed_door_is_floor_to_the_values_and_a_toggle_on_the_way():
    seen = _seen(_view({(3, 5): (4, 0, 1)}))  # a red closed door in front
    x, y, _ = seen.pose()
    assert seen.codes()[x, y - 1] == 0 and seen.shut_ahead() and seen.door_ahead() == ("red", 1)


def test_a_locked_door_is_a_wall_until_its_key_is_held():
    locked = {(3, 5): (4, 0, 2)}
    seen = _seen(_view(locked))
    x, y, _ = seen.pose()
    assert seen.codes()[x, y - 1] == 1 and not seen.shut_ahead()
    held = _seen(_view(locked, carrying=(5, 0, 0)))  # holding a red key
    assert held.codes()[x, y - 1] == 0 and held.shut_ahead()
    other = _seen(_view(locked, carrying=(5, 2, 0)))  # a blue key does not open it
    assert other.codes()[x, y - 1] == 1


def test_a_closed_door_hides_what_is_behind_it():
    seen = _seen(_view({(3, 5): (4, 0, 1)} | {(x, y): (0, 0, 0) for x in range(7) for y in range(5)}))
    assert seen.frontier().any()  # the cells behind the door are never seen: it is where to look next


def test_the_doors_the_agent_opens_are_kept_in_order():
    from robotask.core.dynamics import Action

    seen = _seen(_view({(3, 5): (4, 0, 1)}))  # a red closed door in front
    seen.observe(int(Action.TOGGLE), _view({(3, 5): (4, 0, 0)}))  # it stands open now
    x, y, _ = seen.pose()
    assert seen.opened_cells(0)[x, y - 1] and not seen.opened_cells(1).any()
    seen.observe(int(Action.TOGGLE), _view({(3, 5): (4, 0, 1)}))  # closing it opens nothing
    assert len(seen.opened) == 1


def test_an_object_the_agent_moves_keeps_the_cell_it_was_first_seen_in():
    from robotask.core.dynamics import Action

    ball = (6, 0, 0)  # a red ball in front
    seen = _seen(_view({(3, 5): ball}))
    seen.observe(int(Action.PICKUP), _view({}, carrying=ball))
    seen.observe(int(Action.LEFT), _view({}, carrying=ball) | {"direction": 2})
    seen.observe(int(Action.DROP), _view({(3, 5): ball}) | {"direction": 2})
    x, y, _ = seen.pose()  # the layout grew as the agent looked left: its cells are counted from the new corner
    assert seen.moved() == [((x - 1, y), (x, y - 1))]  # now left of the agent, first seen in front of it


@pytest.mark.parametrize(
    ("left", "forward", "frontier", "door", "expected"),
    [
        (3, 1, 20, False, "forward"),  # a glance aside at 3 of 20 cells to look at: walking on instead
        (6, 1, 20, False, "left"),  # one that shows GLANCE or more is taken
        (2, 1, 3, False, "left"),  # in a room with no door seen, half of what is left is worth a turn
        (2, 1, 3, True, "forward"),  # with a door seen, more lies beyond: not half of it
        (3, 1, 3, True, "left"),  # but every cell left to look at is
        (3, 0, 20, False, None),  # nothing worth a turn, and walking on shows nothing: the values choose
    ],
)
def test_a_turn_to_look_is_taken_only_where_it_shows_enough(monkeypatch, left, forward, frontier, door, expected):
    from robotask.core.dynamics import Action

    seen = _seen(_view({(0, 0): (4, 0, 1)} if door else {}))  # a red closed door far left
    assert bool(seen.doors) == door
    near = np.zeros_like(seen.cells, dtype=bool)
    near.flat[:frontier] = True
    monkeypatch.setattr(seen, "_frontier_cells", lambda: near)
    x, y, d = seen.x, seen.y, seen.d
    shown = {(x, y, (d - 1) % 4): left, (x, y, (d + 1) % 4): 0}
    monkeypatch.setattr(seen, "revealed", lambda px, py, pd, _near: (shown.get((px, py, pd), forward), 0))
    names = {int(Action.LEFT): "left", int(Action.RIGHT): "right", int(Action.FORWARD): "forward"}
    action = seen.best_look()
    assert (None if action is None else names[action]) == expected


def test_cells_never_seen_in_a_line_of_walls_are_looked_at_once_nothing_else_is_left():
    """A cell never seen between walls of a row or a column (or beyond two of them) can only be a wall or a door: it
    is a place to look only once every other cell next to seen floor has been seen, unless a door is what the agent
    looks for. A cell in a room's corner is not in a line of walls, and stays one."""
    from robotask.core.dynamics import EMPTY, WALL
    from robotask.core.loop.seen import UNSEEN

    seen = _seen(_view({}))
    rows = [  # x across, y down, from the map's cell (10, 10)
        "#?###",
        "#..?#",
        "?...#",
        "#..?#",
        "#####",
    ]
    seen.cells[:] = UNSEEN
    code = {"#": WALL, ".": EMPTY, "?": UNSEEN}
    for y, row in enumerate(rows):
        for x, c in enumerate(row):
            seen.cells[10 + x, 10 + y] = code[c]
    seen.doors = {}

    def cells() -> set[tuple[int, int]]:
        return {(int(x) - 10, int(y) - 10) for x, y in zip(*np.nonzero(seen._frontier_cells()))}

    # (1, 0) between walls of the top row, (0, 2) of the left column: walls or doors; (3, 1) a corner, (3, 3) floor
    assert cells() == {(3, 1), (3, 3)}
    with seen.seeking_doors():  # looking for a door ("open the red door"): where doors are is a place to look
        assert cells() == {(1, 0), (0, 2), (3, 1), (3, 3)}
    assert not seen.doors_sought and cells() == {(3, 1), (3, 3)}
    seen.cells[13, 11] = seen.cells[13, 13] = EMPTY
    assert cells() == {(1, 0), (0, 2)}  # nothing else left: now they are looked at


class _Pocket:
    """A room for :meth:`Actor._put_aside`: a 5x5 layout, walls round it, the agent at (1, 3) facing north."""

    def __init__(self, objects: list[tuple[int, int]]) -> None:
        from robotask.core.dynamics import FIRST_OBJECT, WALL

        self.layout = np.full((5, 5), WALL, dtype=np.uint8)
        self.layout[1:4, 1:4] = 0
        for cell in objects:
            self.layout[cell] = FIRST_OBJECT

    def codes(self) -> np.ndarray:
        return self.layout

    def pose(self) -> tuple[int, int, int]:
        return 1, 3, 3

    def carrying(self) -> None:
        return None

    def origin(self) -> tuple[int, int]:
        return 0, 0

    def frontier(self) -> None:
        return None


@pytest.mark.parametrize(
    ("objects", "back", "moves", "reachable", "expected"),
    [
        ([], [], 1, True, "drop"),  # the cell in front keeps the way open
        ([], [(1, 2)], 1, True, "right"),  # one was taken from it: it is a way, the next cell around instead
        ([(2, 3)], [], 17, False, "forward"),  # nowhere keeps the way: not down in the last way out of a pocket
        ([], [], 17, False, "drop"),  # but down where a way out is left
    ],
)
def test_an_object_in_the_way_goes_down_where_none_was_taken_from_and_never_shuts_the_agent_in(
    agent, monkeypatch, objects, back, moves, reachable, expected
):
    from robotask.core.dynamics import Action
    from robotask.core.loop.acting import Actor

    room = _Pocket(objects)
    actor = Actor(room, agent.values, 100, lambda *a, **k: None)
    monkeypatch.setattr(actor, "_reachable", lambda *a: reachable)
    monkeypatch.setattr(actor, "_cutting", lambda codes: lambda cell: False)
    codes, pose = room.codes(), np.array([room.pose()])
    action, _ = actor._put_aside(codes, pose, 50, codes, actor.marker(), 0, moves, back)
    names = {Action.DROP: "drop", Action.RIGHT: "right", Action.LEFT: "left", Action.FORWARD: "forward"}
    assert names[action] == expected


class _TwoRooms:
    """A map for :meth:`Actor.look`: 9x9, a wall at x = 4 with a doorway at (4, 3), the agent at (6, 3) facing east
    in the right room; that room's one cell never seen, (7, 1), is cut off by two objects, the left room's, (1, 1), is
    not."""

    def __init__(self, held: ObjectDesc | None) -> None:
        from robotask.core.dynamics import FIRST_OBJECT, WALL

        self.layout = np.full((9, 9), WALL, dtype=np.uint8)
        self.layout[1:8, 1:8] = 0
        self.layout[4, :] = WALL
        self.layout[4, 3] = 0
        self.layout[7, 1] = self.layout[1, 1] = WALL  # never seen: walls to the values, places to look to the agent
        self.layout[6, 1] = self.layout[7, 2] = FIRST_OBJECT + 1
        self.held = held

    def codes(self) -> np.ndarray:
        return self.layout

    def pose(self) -> tuple[int, int, int]:
        return 6, 3, 0

    def carrying(self) -> ObjectDesc | None:
        return self.held

    def origin(self) -> tuple[int, int]:
        return 0, 0

    def frontier(self) -> np.ndarray:
        cells = np.zeros(self.layout.shape, dtype=bool)
        cells[7, 1] = cells[1, 1] = True
        return cells

    def room_here(self) -> np.ndarray:
        cells = np.zeros(self.layout.shape, dtype=bool)
        cells[5:8, 1:8] = True
        return cells

    def best_look(self) -> None:
        return None


@pytest.mark.parametrize("holding", [True, False])
def test_holding_something_the_agent_looks_beyond_a_room_whose_rest_objects_cut_off(agent, holding):
    """Its hands free, the agent clears the way to the rest of the room (``look`` leaves it to ``explore``); holding
    what it needs, it cannot, so it looks in the rooms beyond first."""
    from robotask.core.kinds import Outcome
    from robotask.core.loop.acting import Act, Actor
    from robotask.core.loop.batching import answer

    room = _TwoRooms(agent.values.voc.goals[2] if holding else None)
    actor = Actor(room, agent.values, 100, lambda *a, **k: None)
    steps = actor.look(Outcome("look", None, []), {})
    acted = False
    with contextlib.suppress(StopIteration):  # look ends without acting: nothing it can reach to look at
        request = next(steps)
        while not isinstance(request, Act):
            request = steps.send(answer(request))
        acted = True
    assert acted == holding


def test_what_the_agent_cannot_play_is_named():
    with pytest.raises(ObservationError, match="lava"):
        _seen(_view({(3, 5): (9, 0, 0)}))


def _play(agent, level: str, seeds: range) -> list[tuple[int, str, bool]]:
    from robotask.core.loop.babyai import make

    env = make(level)
    played = []
    for seed in seeds:
        with contextlib.redirect_stdout(io.StringIO()):
            obs, _ = env.reset(seed=seed)
        policy = agent.policy()
        seen = {"image": obs["image"].copy(), "direction": int(obs["direction"]), "mission": obs["mission"]}
        policy.reset(seen)
        reward, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.act(seen))
            seen = {"image": obs["image"].copy(), "direction": int(obs["direction"]), "mission": obs["mission"]}
            done = terminated or truncated
        played.append((seed, obs["mission"], reward > 0))
    return played


@pytest.mark.parametrize(
    "level",
    [
        "GoToDoor",
        "OpenDoorLoc",
        "OpenDoorsOrderN4",
        "UnlockLocal",
        "GoToObjMazeS4",
        "BlockedUnlockPickup",
        "GoToSeqS5R2",
    ],
)
def test_the_policy_opens_doors_fetches_keys_and_crosses_rooms(agent, level):
    played = _play(agent, level, range(500, 504))
    assert all(won for _, _, won in played), [p for p in played if not p[2]]


@pytest.mark.parametrize(
    "level, seed",
    [
        ("BossLevel", 3003),  # "go to a grey box and put a box next to the blue door": a door as the anchor
        ("KeyInBox", 3000),  # the key of the locked door is in a box
        ("UnlockToUnlock", 3000),  # a key behind another locked door
        ("BossLevel", 3015),  # "... the box on your right": in the room the agent started in only
        ("UnlockPickupDist", 3004),  # the key put down so that an object in the doorway can be moved
    ],
)
def test_doors_as_anchors_keys_in_boxes_and_places_of_the_start_room(agent, level, seed):
    played = _play(agent, level, range(seed, seed + 1))
    assert played[0][2], played


@pytest.mark.parametrize(
    "level, seed",
    [
        ("BlockedUnlockPickup", 20261288),  # the locked door is seen only by turning: a ball stands in front of it
        ("UnlockLocalDist", 20261266),  # two objects in front of the door, one of them its key: never put back
        ("UnlockPickupDist", 20261254),  # a key put down beside the doorway would shut the agent in
        ("KeyCorridorS3R1", 20261218),  # a corridor between two doors: the key goes down where it can
        ("MoveTwoAcrossS8N9", 20261220),  # the anchor's free cells cut off: put down, cleared, picked up again
        ("PutNextS7N4", 20261411),  # objects in every cell next to the anchor: one is moved away
        ("Unlock-v1", 20261297),  # a door far across the maze: every object a wall while going there
        ("MiniBossLevel", 20261373),  # the door to open was opened on the way
        ("MiniBossLevel", 20261414),  # "the grey ball on your left", moved out of the way before: still that ball
        ("BossLevelNoUnlock", 20261340),  # the start room's one door shut by a ball put next to it: moved again
        ("BossLevel", 7000016),  # "put the box behind you next to the red door": the box's place kept
        ("SynthS5R2", 20261313),  # a key fetched for a door while looking for the anchor: the box picked up again
        ("MiniBossLevel", 13000114),  # the only way on is a locked door with its key in front of it: fetched
        ("MiniBossLevel", 13000123),  # holding the box, a ball in front of the locked door: put down, cleared
        ("MiniBossLevel", 13000163),  # the ball put down, then moved out of the way: picked up where it went
        ("SynthS5R2", 13000128),  # a blocker held in a pocket of objects and doors: put down beyond the door
        ("SynthS5R2", 23000013),  # a key taken out of two doorways in turn: put down in neither again
        ("SynthS5R2", 23000115),  # holding a box, an object past the door shuts the way too: down short of it
        ("SynthS5R2", 23000087),  # three objects taken out of one way in turn: none put back where one was
        ("MoveTwoAcrossS8N9", 23000083),  # an object in the way carried back and forth between two cells: not again
        ("BossLevel", 25000187),  # holding the ball to put, the rest of the room cut off by boxes: rooms beyond first
    ],
)
def test_crowded_rooms_full_hands_and_far_doors(agent, level, seed):
    played = _play(agent, level, range(seed, seed + 1))
    assert played[0][2], played


def test_holding_an_object_in_the_way_with_nowhere_to_put_it_down_ends_with_a_reason_not_a_spin(agent):
    from robotask.core.loop.agent import Refusal
    from robotask.core.loop.babyai import make

    env = make("SynthS5R2")  # a room full of objects: the box held goes down nowhere that leaves a way out
    with contextlib.redirect_stdout(io.StringIO()):
        obs, _ = env.reset(seed=23000095)
    policy = agent.policy()
    policy.reset(obs)
    with pytest.raises(Refusal, match="can't reach"):
        for _ in range(env.unwrapped.max_steps):
            obs, _, terminated, truncated, _ = env.step(policy.act(obs))
            assert not (terminated or truncated)
    assert env.unwrapped.step_count < env.unwrapped.max_steps


@pytest.mark.parametrize(
    "text, obj, place, anchor",
    [
        ("put the key on your right next to a red ball", "the key", Place.RIGHT, "a red ball"),
        ("put the ball right next to the box", "the ball", None, "the box"),
        ("put the box on your left next to the grey door", "the box", Place.LEFT, "the grey door"),
    ],
)
def test_right_after_your_is_a_place_not_right_next_to(text, obj, place, anchor):
    task = read_task(text)
    assert (task.verb, task.object_text, task.place, task.anchor_text) == (Verb.PUT_NEXT_TO, obj, place, anchor)


def test_a_put_next_to_a_door_keeps_the_place_of_its_object(agent):
    (clause,) = agent.read_mission("put the box behind you next to the red door in front of you")
    assert clause.request is not None and clause.request.obj is not None
    assert clause.request.obj.place is Place.BEHIND
    assert clause.request.anchor_door == DoorClause(Verb.PUT_NEXT_TO, "red", Place.FRONT)


def test_results_spread_over_processes_are_those_of_one_process_beyond_one_room(agent):
    from functools import partial

    from robotask.core.loop.agent import Agent
    from robotask.core.loop.babyai import run

    levels = ["OpenTwoDoors", "KeyCorridorS3R1"]
    one = run(agent, levels, 10, 60, observe="view")
    two = run(None, levels, 10, 60, None, "view", 2, partial(Agent.for_world, "two"))
    for level in one:
        for a, b in zip(one[level], two[level], strict=True):
            a.decision_ms = b.decision_ms = []
            assert a == b


def test_say_carries_out_a_request_of_two_clauses_asking_at_the_start_of_the_second(tmp_path):
    import json

    from typer.testing import CliRunner

    from robotask.cli.app import app

    args = ["say", "pick up the red key, then put it next to the box", "--user", "ann", "--seed", "3"]
    result = CliRunner().invoke(app, [*args, "--answer", "yellow", "--json", "--profiles-dir", str(tmp_path)])
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout.strip().splitlines()[-1])
    first, second = record["clauses"]
    assert first["text"] == "pick up the red key" and first["picked"]["colour"] == "red" and not first["questions"]
    assert second["questions"] == ["Next to which box: the red, the green or the yellow one?"]
    assert record["status"] == "done" and record["anchor"] == {"type": "box", "colour": "yellow", "material": None}


def test_babyai_plays_a_level_beyond_one_room_and_says_why_an_episode_ended(tmp_path):
    import json

    from typer.testing import CliRunner

    from robotask.cli.app import app

    out = tmp_path / "b.json"
    result = CliRunner().invoke(app, ["babyai", "OpenDoorsOrderN2", "--episodes", "4", "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert data["levels"][0]["success"] == 1.0 and data["levels"][0]["observe"] == "view"
    assert all(e["message"] is None for e in data["episodes"])


def test_a_seed_minigrid_cannot_generate_is_reported_and_left_out_of_every_rate(tmp_path, monkeypatch):
    """minigrid's generator never returns for SynthS5R2 seed 31000803 (it draws a cell for the agent until one is
    free, and none is): the episode is recorded as not generated, played by neither agent nor bot and left out of
    the rates, and the run goes on to the next seed instead of hanging."""
    import json

    from typer.testing import CliRunner

    from robotask.cli.app import app
    from robotask.core.loop import babyai

    monkeypatch.setattr(babyai, "RESET_SECONDS", 0.5)
    out = tmp_path / "s.json"
    args = ["babyai", "SynthS5R2", "--seed", "31000802", "--episodes", "2", "--jobs", "1", "--json", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "not generated 1" in " ".join(result.output.split())
    data = json.loads(out.read_text())
    first, hung = data["episodes"]
    assert first["generated"] and first["actions"] and first["mission"]
    assert not hung["generated"] and hung["seed"] == 31000803 and not hung["actions"] and "0.5 s" in hung["message"]
    level = data["levels"][0]
    assert level["episodes"] == 1 and level["not_generated"] == 1
    assert level["success"] == float(first["success"]) and level["bot_success"] == float(first["bot_success"])
