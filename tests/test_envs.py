"""The environment checks minigrid runs on its own environments, run on every robotask id: the gymnasium API
checker without unexpected warnings, seeded determinism of whole rollouts, render modes, the grid a seed makes,
positions and rewards within their bounds."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from robotask.core.registration import env_ids

IDS = sorted(env_ids())
STEPS = 60


def _equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    return a == b


@pytest.mark.parametrize("env_id", IDS)
def test_the_api_checker_passes_without_warnings(env_id):
    env = gym.make(env_id, disable_env_checker=True).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", IDS)
def test_a_seed_gives_the_same_rollout(env_id):
    a, b = gym.make(env_id), gym.make(env_id)
    obs_a, info_a = a.reset(seed=0)
    obs_b, info_b = b.reset(seed=0)
    assert _equal(obs_a, obs_b) and _equal(info_a, info_b)
    a.action_space.seed(0)
    for t in range(STEPS):
        action = a.action_space.sample()
        out_a, out_b = a.step(action), b.step(action)
        assert _equal(out_a, out_b), t
        assert a.observation_space.contains(out_a[0])
        if out_a[2] or out_a[3]:
            assert _equal(a.reset(seed=t), b.reset(seed=t))


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_rendering_is_the_observed_frame(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    obs, _ = env.reset(seed=3)
    assert np.array_equal(env.render(), obs["rgb"])
    env.step(env.action_space.sample())
    assert env.render().shape == obs["rgb"].shape


@pytest.mark.parametrize("env_id", IDS)
def test_random_episodes_stay_in_bounds(env_id):
    env = gym.make(env_id).unwrapped
    for seed in range(1337, 1340):  # a seed always makes the same grid
        env.reset(seed=seed)
        first = env.grid.encode()
        env.reset(seed=seed)
        assert np.array_equal(first, env.grid.encode())
    env.reset(seed=0)
    env.action_space.seed(0)
    episodes = 0
    while episodes < 3:
        _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert 0 < env.agent_pos[0] < env.width - 1 and 0 < env.agent_pos[1] < env.height - 1
        assert 0 <= reward <= 1
        assert str(env)
        if terminated or truncated:
            episodes += 1
            env.reset()
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_max_steps_is_taken_as_every_minigrid_env_takes_it(env_id):
    env = gym.make(env_id, max_steps=50)
    env.reset(seed=0)
    assert env.unwrapped.max_steps == 50
    env = gym.make(env_id)
    env.reset(seed=0)
    assert env.unwrapped.max_steps == env_ids()[env_id].budget
