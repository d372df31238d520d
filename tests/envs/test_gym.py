"""The Gymnasium registration: gymnasium.make("pomrl/MiniPommerman-v0") after ``import pomrl.envs``."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pomrl.envs  # noqa: F401  (registers the id)
from pomrl.envs import GYM_ID, MiniPommermanGymEnv


@pytest.mark.parametrize("opponent", ["static", "random", "simple", "safe_random"])
def test_make_and_check_env(opponent):
    env = gymnasium.make(GYM_ID, opponent=opponent)
    assert env.observation_space == gymnasium.spaces.Box(0.0, 1.0, (28, 8, 8), np.float32)
    assert env.action_space == gymnasium.spaces.Discrete(6)
    check_env(env.unwrapped, skip_render_check=True)


def test_episode_and_seeding():
    env = gymnasium.make(GYM_ID, opponent="random", render_mode="ansi")

    def episode(seed):
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        traj = [obs.copy()]
        total = 0.0
        for _ in range(800):
            obs, r, term, trunc, info = env.step(int(rng.integers(6)))
            traj.append(obs.copy())
            total += r
            assert env.observation_space.contains(obs) and not trunc
            assert info["action_mask"].dtype == np.bool_ and info["action_mask"][0]
            if term:
                break
        assert term and info["outcome"] in (-1, 0, 1) and info["episode_reward"] == total
        return np.stack(traj), info["seat"]

    a, _ = episode(3)
    b, _ = episode(3)
    c, _ = episode(4)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)
    assert "learner plays agent" in env.render()


def test_rgb_render_and_bad_input():
    env = gymnasium.make(GYM_ID, render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.shape[2] == 3
    with pytest.raises(ValueError, match="action"):
        env.unwrapped.step(7)
    with pytest.raises(ValueError, match="render_mode"):
        MiniPommermanGymEnv(render_mode="tty")
    check_env(gymnasium.make(GYM_ID, render_mode="rgb_array").unwrapped)  # with its render checks
