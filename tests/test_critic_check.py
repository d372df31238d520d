"""pomrl.critic_check: the critic's values against the discounted returns of the games they were seen in."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pomrl.critic_check import main, play_values, summarise
from pomrl.models import make_actor_critic


def test_summary_of_a_constant_and_of_an_exact_critic():
    g = np.array([1.0, 0.5, -1.0, -0.25])
    const = summarise(np.full(4, 0.3), g)
    assert const["explained_variance"] == pytest.approx(0.0) and const["value_sd"] == 0.0
    assert np.isnan(const["corr"])  # a constant says nothing about the order of the returns
    exact = summarise(g.copy(), g)
    assert exact["explained_variance"] == pytest.approx(1.0) and exact["corr"] == pytest.approx(1.0)
    assert summarise(np.zeros(0), np.zeros(0))["states"] == 0


def test_played_returns_are_the_discounted_game_rewards_and_the_values_the_critics():
    torch.manual_seed(0)
    cfg = {"model": {"compute_dtype": "float32"}, "opp": {"name": "static"}, "algo": {"gamma": 0.9}, "env": {}}
    model = make_actor_critic(cfg["model"])
    with torch.no_grad():  # V(s) = 0.25 everywhere
        model.get_value_head().module.weight.zero_()
        model.get_value_head().module.bias.fill_(0.25)
    values, returns = play_values(model, cfg, steps=80, games=4, seed=3)
    assert values.size == returns.size > 0  # an untrained policy ends games within 80 steps
    assert np.allclose(values, 0.25)
    # a game's last state carries its reward (+1 / -1, paper ties -1); the others that reward discounted
    ends = np.flatnonzero(np.isclose(np.abs(returns), 1.0))
    assert ends.size >= 1 and np.all(np.abs(returns) <= 1.0 + 1e-9)
    k = ends[0]
    if k >= 1:
        assert returns[k - 1] == pytest.approx(0.9 * returns[k])
    s = summarise(values, returns)
    assert s["value_sd"] == pytest.approx(0.0, abs=1e-6)


def test_a_missing_checkpoint_is_a_one_line_error(tmp_path):
    with pytest.raises(SystemExit, match="pomrl.critic_check: checkpoint .*no such file or run directory"):
        main([f"ckpt={tmp_path / 'nope'}"])
    with pytest.raises(SystemExit, match="ckpt= is required"):
        main([])
    with pytest.raises(SystemExit, match="steps and games must be >= 1"):
        main([f"ckpt={tmp_path}", "steps=0"])
