import doctest
import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from robotask.core import attributes, planner
from robotask.core.attributes import ObjectDesc, vocabulary
from robotask.core.planner import FORWARD, LEFT, PICKUP, RIGHT, optimal_steps, shortest_pickup
from robotask.core.registration import env_ids
from robotask.core.spec import WorldSpec
from robotask.core.world import (
    PickupEnv,
    PlacedObject,
    Scene,
    SceneError,
    render_frames,
    sample_scene,
    shade,
)


def test_doctests():
    for module in (attributes, planner):
        assert doctest.testmod(module).failed == 0


def test_vocabularies():
    two, three = vocabulary("two"), vocabulary("three")
    assert len(two.tokens) == 9 and len(two.goals) == 18
    assert len(three.tokens) == 8 and len(three.goals) == 18
    assert "pickup_metal" in three.tokens and "pickup_grey" in two.tokens
    assert three.satisfies(ObjectDesc("ball", "red", "metal"), "pickup_metal")
    with pytest.raises(ValueError):
        vocabulary("four")


@pytest.mark.parametrize("setting", ["random", "1", "2", "3", "4"])
def test_scene_invariants(world, setting):
    voc = vocabulary(world)
    for ambiguity in voc.class_names:
        rng = np.random.default_rng(7)
        for _ in range(40):
            sc = sample_scene(WorldSpec(world), rng, setting, ambiguity)
            assert len(sc.objects) == 5
            positions = [o.pos for o in sc.objects] + [sc.agent_pos]
            assert len(set(positions)) == 6
            assert all(1 <= x <= 5 and 1 <= y <= 5 for x, y in positions)
            goal = sc.goal_object.desc
            sharing = sum(o.desc.get(ambiguity) == goal.get(ambiguity) for o in sc.objects[1:])
            if setting != "random":
                assert sharing >= int(setting)
            steps = optimal_steps(
                (*sc.agent_pos, sc.agent_dir), {o.pos for o in sc.objects}, [sc.goal_object.pos], size=7
            )
            assert steps is not None and steps <= 20


def test_scenes_reproducible(world):
    a = [sample_scene(WorldSpec(world), np.random.default_rng(3)) for _ in range(3)]
    assert a[0] == a[1] == a[2]
    assert sample_scene(WorldSpec(world), np.random.default_rng(4)) != a[0]


def test_bad_settings():
    rng = np.random.default_rng(0)
    with pytest.raises(SceneError):
        sample_scene(WorldSpec("two"), rng, "2", "material")
    with pytest.raises(SceneError):
        sample_scene(WorldSpec("two"), rng, "5", "type")


def test_planner_hand_made():
    # facing right with the object two cells ahead: forward, pickup
    assert shortest_pickup((1, 1, 0), {(3, 1)}, [(3, 1)], size=7) == [FORWARD, PICKUP]
    # object behind: turn twice, pickup
    assert len(shortest_pickup((3, 3, 0), {(2, 3)}, [(2, 3)], size=7)) == 3
    # object directly left of the agent facing up: turn left, pickup
    assert shortest_pickup((3, 3, 3), {(2, 3)}, [(2, 3)], size=7) == [LEFT, PICKUP]
    # a wall of objects forces a detour: target at (3,1), blockers at (2,1) and (2,2), agent at (1,1) facing right
    path = shortest_pickup((1, 1, 0), {(2, 1), (2, 2), (3, 1)}, [(3, 1)], size=7)
    assert path is not None and len(path) == 9
    assert shortest_pickup((1, 1, 0), set(), [], size=7) is None
    assert RIGHT in shortest_pickup((1, 1, 3), {(2, 1)}, [(2, 1)], size=7)


@settings(max_examples=300, deadline=None)
@given(
    st.permutations([(x, y) for x in range(1, 6) for y in range(1, 6)]),
    st.integers(1, 18),
    st.integers(0, 3),
    st.integers(0, 3),
)
def test_shortest_pickup_is_a_shortest_pickup(cells, n_objects, direction, n_targets):
    """Against brute force over every action sequence of up to 6 moves: the path is valid, ends facing a target,
    and none shorter exists; optimal_steps is its length."""
    objects, start = cells[:n_objects], (*cells[n_objects], direction)
    targets, blocked = set(objects[:n_targets]), set(objects)

    def walk(pose, actions):
        x, y, d = pose
        for a in actions:
            if a == FORWARD:
                nx, ny = x + planner.DIR_VEC[d][0], y + planner.DIR_VEC[d][1]
                if 0 < nx < 6 and 0 < ny < 6 and (nx, ny) not in blocked:
                    x, y = nx, ny
            else:
                d = (d + (1 if a == RIGHT else -1)) % 4
        return x, y, d

    def faces_target(pose):
        x, y, d = pose
        return (x + planner.DIR_VEC[d][0], y + planner.DIR_VEC[d][1]) in targets

    path = shortest_pickup(start, blocked, targets, size=7)
    assert optimal_steps(start, blocked, targets, size=7) == (None if path is None else len(path))
    if path is not None:
        assert path[-1] == PICKUP and PICKUP not in path[:-1] and faces_target(walk(start, path[:-1]))
    moves = len(path) - 1 if path is not None else 6
    shorter = (seq for n in range(min(moves, 7)) for seq in itertools.product((LEFT, RIGHT, FORWARD), repeat=n))
    assert not any(faces_target(walk(start, seq)) for seq in shorter)


def test_check_env():
    assert {"robotask/Pickup2-v0", "robotask/Pickup3-v0", "robotask/Pickup2-12x12-v0"} <= set(env_ids())
    for name, spec in env_ids().items():
        env = gym.make(name)
        assert env.unwrapped.world_spec == spec
        check_env(env.unwrapped, skip_render_check=True)
        obs, _ = env.reset(seed=1)
        assert obs["rgb"].shape == (spec.grid * 12, spec.grid * 12, 3) and obs["grid"].shape == (
            spec.grid,
            spec.grid,
            4,
        )


@pytest.mark.parametrize("room", [3, 8, 12, 16])
def test_scene_invariants_in_other_rooms(world, room):
    spec = WorldSpec(world, room)
    rng = np.random.default_rng(room)
    for _ in range(20):
        sc = sample_scene(spec, rng, "2", "colour")
        assert len(sc.objects) == 1 + spec.distractors and sc.codes().shape == (room + 2, room + 2)
        positions = [o.pos for o in sc.objects] + [sc.agent_pos]
        assert len(set(positions)) == len(positions) and all(1 <= x <= room and 1 <= y <= room for x, y in positions)
        steps = sc.steps_to_nearest(sc.goal_object.desc)
        assert steps is not None and steps <= spec.budget


def test_world_specs_and_their_limits(monkeypatch):
    assert (WorldSpec().room, WorldSpec().distractors, WorldSpec().budget) == (5, 4, 20) and WorldSpec().is_thesis_room
    assert (WorldSpec(room=8).distractors, WorldSpec(room=12).budget) == (8, 48)
    assert WorldSpec.from_dict(WorldSpec("three", 9, 2, 30).as_dict()) == WorldSpec("three", 9, 2, 30)
    for bad in (
        dict(room=1),
        dict(room=19),
        dict(room=2),
        dict(room=3, distractors=8),
        dict(budget=0),
        dict(world="four"),
    ):
        with pytest.raises(ValueError):
            WorldSpec(**bad)
    from robotask.core import world as world_module

    monkeypatch.setattr(world_module, "SAMPLE_TRIES", 0)
    with pytest.raises(SceneError, match="within 1 steps"):
        sample_scene(WorldSpec(room=5, distractors=4, budget=1), np.random.default_rng(0))
    monkeypatch.undo()
    with pytest.raises(SceneError, match="needs 4 distractors"):
        sample_scene(WorldSpec(room=5, distractors=2), np.random.default_rng(0), "4", "type")
    with pytest.raises(SceneError, match="does not fit"):
        PickupEnv(WorldSpec(room=8)).reset(options={"scene": sample_scene(WorldSpec(), np.random.default_rng(0))})


def test_frames_match_minigrid(world):
    env = PickupEnv(WorldSpec(world), tile_size=12)
    obs, _ = env.reset(seed=5)
    assert obs["rgb"].shape == (84, 84, 3)
    assert np.array_equal(obs["rgb"], env.grid.render(12, env.agent_pos, env.agent_dir))


def test_metal_darker_than_plastic():
    metal, plastic = np.array(shade("red", "metal")), np.array(shade("red", "plastic"))
    assert metal.sum() < plastic.sum()
    sc = Scene(
        WorldSpec("three"),
        (
            PlacedObject(ObjectDesc("ball", "red", "metal"), (2, 2)),
            PlacedObject(ObjectDesc("ball", "red", "plastic"), (4, 2)),
        ),
        (3, 4),
        3,
    )
    codes = sc.codes()[None]
    frame = render_frames("three", codes, np.array([[3, 4]]), np.array([3]), 12)[0]
    metal_tile, plastic_tile = frame[24:36, 24:36], frame[24:36, 48:60]
    assert (metal_tile == metal).all(-1).any() and (plastic_tile == plastic).all(-1).any()
    env = PickupEnv(WorldSpec("three"))
    obs, _ = env.reset(options={"scene": sc})
    assert obs["grid"][2, 2, 2] == 1 and obs["grid"][4, 2, 2] == 2


def test_env_episode_semantics():
    goal = ObjectDesc("key", "blue")
    sc = Scene(
        WorldSpec("two"), (PlacedObject(goal, (3, 2)), PlacedObject(ObjectDesc("ball", "red"), (3, 4))), (3, 3), 3
    )
    env = PickupEnv(WorldSpec("two"))
    env.reset(options={"scene": sc})
    # turn around and pick the wrong ball: no termination, the ball is carried
    env.step(RIGHT), env.step(RIGHT)
    _, reward, terminated, _, info = env.step(PICKUP)
    assert info["picked"] == ObjectDesc("ball", "red") and not terminated and reward == 0
    _, _, _, _, _ = env.step(4)  # drop it back
    assert any(o.desc == ObjectDesc("ball", "red") for o in env.objects())
    env.step(LEFT), env.step(LEFT)
    _, reward, terminated, _, info = env.step(PICKUP)
    assert terminated and reward > 0 and info["picked"] == goal


def test_the_tiles_kept_on_disk_are_the_tiles_minigrid_draws(tmp_path, monkeypatch):
    from robotask.core import tile_cache
    from robotask.core.world import tile_table

    monkeypatch.setenv(tile_cache.ENV_VAR, "")
    tile_table.cache_clear()
    drawn = tile_table("three", 8).copy()
    monkeypatch.setenv(tile_cache.ENV_VAR, str(tmp_path / "cache"))
    for _ in range(2):  # drawn and kept, then read back
        tile_table.cache_clear()
        assert np.array_equal(tile_table("three", 8), drawn)
    (kept,) = (tmp_path / "cache").iterdir()
    kept.write_bytes(b"not a table")  # a damaged file is drawn again
    tile_table.cache_clear()
    assert np.array_equal(tile_table("three", 8), drawn)
    monkeypatch.setenv(tile_cache.ENV_VAR, str(tmp_path / "a file"))
    (tmp_path / "a file").write_text("x")  # a folder that cannot be made: drawn, nothing kept
    tile_table.cache_clear()
    assert np.array_equal(tile_table("three", 8), drawn)
    tile_table.cache_clear()
