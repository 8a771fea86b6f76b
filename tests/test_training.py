import numpy as np
import pytest
import torch

from robotask.core.attributes import vocabulary
from robotask.core.dynamics import step_layouts
from robotask.core.planner import extended_values
from robotask.core.spec import WorldSpec
from robotask.core.training import RewardConfig, TrainConfig, VecWorld, targets, train_values
from robotask.core.values import NetworkConfig, ValueFunctions
from robotask.core.world import PickupEnv, sample_scene

TINY = NetworkConfig(cell_channels=8, cell_features=8, iterations=6)


def tiny(**settings) -> TrainConfig:
    """A training run of a few hundred steps (no evaluation before the end): ``settings`` over the common ones."""
    common = dict(
        env_steps=600,
        n_envs=8,
        batch_size=16,
        eval_every=10_000,
        eval_episodes=2,
        final_eval_episodes=2,
        buffer_size=2000,
        network=TINY,
    )
    return TrainConfig(**{**common, **settings})


def test_tiny_training_run_writes_a_loadable_artifact(tmp_path, world):
    config = tiny(
        world=world,
        warmup_steps=200,
    )
    manifest = train_values(config, tmp_path / "vf").manifest
    assert manifest["env_steps"] >= 600 and manifest["updates"] > 0
    assert set(manifest["metrics"]["base_task_success"]) == set(vocabulary(world).tokens)
    vf = ValueFunctions.load(tmp_path / "vf", world)
    assert vf.manifest["seed"] == 0 and vf.manifest["schema_version"] == 2
    assert vf.manifest["spec"] == {"world": world, "room": 5, "distractors": 4, "budget": 20}
    env = PickupEnv(WorldSpec(world))
    env.reset(seed=1)
    q = vf.evaluate(env.frame(vf.tile_size)[None], np.array([[*env.agent_pos, env.agent_dir]]))
    assert q.shape == (1, len(vocabulary(world).tokens), 18, 4)
    config.init_from = str(tmp_path / "vf")
    config.env_steps = 0
    train_values(config, tmp_path / "again")  # no updates: the weights are the ones it started from
    again = ValueFunctions.load(tmp_path / "again", world)
    assert np.array_equal(again.evaluate(env.frame(vf.tile_size)[None], np.array([[*env.agent_pos, env.agent_dir]])), q)
    assert again.manifest["config"]["init_from"] == str(tmp_path / "vf")
    assert again.manifest["previous"]["env_steps"] == manifest["env_steps"]
    assert again.manifest["total_env_steps"] == manifest["env_steps"] + again.manifest["env_steps"]


@pytest.mark.parametrize("other_tasks", [1, None])
def test_tiny_training_run_of_the_value_iteration_network(tmp_path, other_tasks):
    config = tiny(
        world="three",
        env_steps=400,
        warmup_steps=200,
        batch_size=8,
        goals_per_state=4,
        other_tasks=other_tasks,
        network=NetworkConfig(arch="value-iteration", iterations=6),
    )
    manifest = train_values(config, tmp_path / "vf").manifest
    assert manifest["updates"] > 0 and manifest["network"]["arch"] == "value-iteration"
    vf = ValueFunctions.load(tmp_path / "vf", "three")
    env = PickupEnv(WorldSpec("three"))
    env.reset(seed=1)
    q = vf.evaluate(env.frame(vf.tile_size)[None], np.array([[*env.agent_pos, env.agent_dir]]))
    assert q.shape == (1, 8, 18, 4) and np.isfinite(q).all()


def test_value_iteration_training_needs_the_rewards_discount_and_settings_in_range(tmp_path):
    with pytest.raises(ValueError, match="n_envs"):
        train_values(TrainConfig(n_envs=0, env_steps=10), tmp_path / "vf")
    with pytest.raises(ValueError, match="iterations"):
        train_values(TrainConfig(network=NetworkConfig(iterations=1), env_steps=10), tmp_path / "vf")
    with pytest.raises(ValueError, match="discount"):
        train_values(
            TrainConfig(network=NetworkConfig(arch="value-iteration", gamma=0.9), env_steps=10), tmp_path / "vf"
        )


def test_a_training_run_in_another_room_records_it_and_serves_any_room(tmp_path):
    config = tiny(
        world="two",
        room=6,
        distractors=3,
        env_steps=300,
        warmup_steps=150,
        batch_size=8,
        goals_per_state=4,
    )
    manifest = train_values(config, tmp_path / "vf").manifest
    assert manifest["spec"] == {"world": "two", "room": 6, "distractors": 3, "budget": 24}
    assert manifest["observation"]["frame"] == [8 * 8, 8 * 8, 3]
    big = WorldSpec("two", 9)
    vf = ValueFunctions.load(tmp_path / "vf", spec=big)
    assert vf.trained.room == 6 and vf.spec == big and vf.iterations == big.budget
    env = PickupEnv(big)
    env.reset(seed=2)
    q = vf.evaluate(env.frame(vf.tile_size)[None], np.array([[*env.agent_pos, env.agent_dir]]))
    assert q.shape == (1, len(vocabulary("two").tokens), 18, 4) and np.isfinite(q).all()


def test_step_layouts_expands_every_action_of_a_state():
    codes = np.zeros((7, 7), dtype=np.uint8)
    codes[0, :] = codes[-1, :] = codes[:, 0] = codes[:, -1] = 1
    codes[3, 2] = 2 + 5  # goal 5 right of the agent at (2, 2), which faces right (direction 0)
    pose = np.repeat([[2, 2, 0]], 4, axis=0)
    next_pose, picked = step_layouts(np.repeat(codes[None], 4, axis=0), pose, np.arange(4))
    assert next_pose.tolist() == [[2, 2, 3], [2, 2, 1], [2, 2, 0], [2, 2, 0]]  # forward is blocked by the object
    assert picked.tolist() == [-1, -1, -1, 5]
    free = step_layouts(codes[None], np.array([[2, 2, 1]]), np.array([2]))
    assert free[0].tolist() == [[2, 3, 1]] and free[1].tolist() == [-1]


def test_vec_world_matches_minigrid_env():
    rng = np.random.default_rng(3)
    for _ in range(5):
        scene = sample_scene(WorldSpec("two"), rng)
        env = PickupEnv(WorldSpec("two"))
        env.reset(options={"scene": scene})
        vec = VecWorld(WorldSpec("two"), 1, np.random.default_rng(0))
        vec.reset(0, scene)
        for action in rng.integers(4, size=20):
            _, _, terminated, _, info = env.step(int(action))
            picked, _ = vec.step(np.array([action]))
            assert tuple(vec.pos[0]) == tuple(env.agent_pos) and vec.dir[0] == env.agent_dir
            if "picked" in info:
                assert env.voc.goals[picked[0]] == info["picked"]
                break
            assert picked[0] == -1


def test_targets_follow_the_extended_reward():
    voc = vocabulary("two")
    member = torch.tensor(voc.membership())
    r = RewardConfig()
    goals = torch.tensor([[0, 1]])  # box red, box green
    bootstrap = torch.zeros(1, len(voc.tokens), 2)
    y = targets(r, member, goals, torch.tensor([0]), bootstrap)
    box, red = voc.tokens.index("pickup_box"), voc.tokens.index("pickup_red")
    ball = voc.tokens.index("pickup_ball")
    assert y[0, box, 0] == r.r_max and y[0, red, 0] == r.r_max and y[0, ball, 0] == r.r_min
    assert torch.all(y[0, :, 1] == r.r_min_bar)  # ended at an object other than goal 1
    y = targets(r, member, goals, torch.tensor([-1]), torch.ones(1, len(voc.tokens), 2))
    assert torch.allclose(y, torch.full_like(y, r.step + r.gamma * 1.0))  # nothing picked up: one step, then bootstrap


def test_exact_values_are_consistent_with_the_planner():
    voc = vocabulary("two")
    r = RewardConfig()
    scene = sample_scene(WorldSpec("two"), np.random.default_rng(11))
    q = extended_values(scene.codes(), 18, voc.membership(), r.r_max, r.r_min, r.r_min_bar, r.step, r.gamma)
    x, y = scene.agent_pos
    goal = voc.goal_index[scene.goal_object.desc]
    token = voc.tokens.index(voc.token_of(scene.goal_object.desc.type))
    assert q[x, y, scene.agent_dir, token, goal].max() > 0


def test_value_probe_error_is_zero_for_the_exact_values_and_counts_only_reachable_goals():
    from robotask.core.training import value_error, value_probe

    probe = value_probe(WorldSpec("two"), RewardConfig(), np.random.default_rng(0), scenes=2)
    assert probe.mask.any() and not probe.mask.all()  # absent goals are left out

    class Exact:
        def cell_features_of_tiles(self, tiles):
            return torch.zeros(len(tiles), 1)

        def forward_cells(self, cells, pose):
            return torch.as_tensor(probe.exact[: len(pose)], dtype=torch.float32)

    assert value_error(Exact(), probe, torch.zeros(30, 2, 2, 3)) < 1e-6


def test_replay_draws_the_asked_share_of_no_op_transitions():
    from robotask.core.training import Replay

    replay = Replay(100, 49)
    codes = np.zeros(49, dtype=np.uint8)
    here, there = np.array([1, 1, 0]), np.array([2, 1, 0])
    for _ in range(20):
        replay.add(codes, here, 2, there, -1)  # a step forward
        replay.add(codes, here, 0, np.array([1, 1, 3]), -1)  # a turn
    replay.add(codes, here, 3, here, -1)  # pickup facing nothing: a no-op
    assert replay.noops == [40]
    idx = replay.sample(10, 0.0, np.random.default_rng(0), noop_fraction=0.5)
    assert idx[0] == 40 and len(idx) == 10  # (never more draws from a pool than it holds)


def test_replay_draws_the_asked_share_of_revisits_and_forgets_overwritten_ones():
    from robotask.core.training import Replay

    replay = Replay(8, 49)
    codes = np.zeros(49, dtype=np.uint8)
    pose = np.array([1, 1, 0])
    for k in range(8):
        replay.add(codes, pose, 0, pose, -1, revisit=k == 3)
    assert replay.revisits == [3]
    idx = replay.sample(4, 0.0, np.random.default_rng(0), revisit_fraction=0.5)
    assert idx[0] == 3 and len(idx) == 4
    assert len(replay.sample(4, 0.9, np.random.default_rng(0), 0.9, 0.9)) == 4  # shares over 1 never overdraw
    for _ in range(8):
        replay.add(codes, pose, 0, pose, -1)
    assert not replay.revisit.any()


def test_tiny_training_run_with_greedy_envs_and_revisit_replay(tmp_path):
    config = tiny(
        world="two",
        warmup_steps=100,
        greedy_envs=4,
        revisit_fraction=0.2,
        eps_fraction=0.1,
    )
    manifest = train_values(config, tmp_path / "vf").manifest
    assert manifest["updates"] > 0 and manifest["config"]["greedy_envs"] == 4


def test_select_goals_puts_present_goals_first_then_their_twins():
    from robotask.core.training import select_goals, twin_goals

    voc = vocabulary("three")
    twins = twin_goals(voc)
    assert twins.sum(axis=1).tolist() == [5] * 18 and not twins.diagonal().any()
    rng = np.random.default_rng(0)
    for _ in range(20):
        scene = sample_scene(WorldSpec("three"), rng)
        goals = select_goals(scene.codes().reshape(1, -1), np.ones(18, dtype=bool), 8, rng, twins)[0]
        present = {voc.goal_index[o.desc] for o in scene.objects}
        assert set(goals[: len(present)]) == present
        rest = goals[len(present) :]
        assert all(twins[list(present)][:, g].any() for g in rest)  # 15 twins at least: no random fill needed
