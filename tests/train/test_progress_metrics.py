"""The progress metrics of issue 11: episode records with kill and discounted return, bomb rates, the policy's
Bomb probability on demonstrator states, Adam step sizes per layer, evaluation rows."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from pomrl.a3c.metrics import COLUMNS, Metrics, adam_step_sizes, layer_parameters, metric_columns
from pomrl.a3c.shared import SharedAdam
from pomrl.a3c.worker import EpisodeTracker
from pomrl.models import make_actor_critic
from pomrl.objectives import a3c_loss, explained_variance, make_a3c_losses


def window(done, reward, kill, outcome):
    """A [2, T] window with the keys the tracker reads (episode_reward = the return on the last step)."""
    done, reward = torch.tensor(done, dtype=torch.bool), torch.tensor(reward, dtype=torch.float32)
    ep = torch.where(done, reward, torch.zeros_like(reward))  # terminal-only rewards: the return is the last one
    nxt = {
        "done": done[..., None],
        "reward": reward[..., None],
        "episode_reward": ep[..., None],
        "outcome": torch.tensor(outcome)[..., None],
        "suicide": torch.zeros_like(done)[..., None],
        "kill": torch.tensor(kill, dtype=torch.bool)[..., None],
    }
    return TensorDict({"next": nxt}, batch_size=done.shape)


def test_episode_tracker_records_kill_and_discounted_return_across_windows():
    gamma = 0.9
    tr = EpisodeTracker(2, gamma)
    # game 0 ends at its 3rd step with +1 (a kill); game 1 runs on into the next window
    end0 = [[0, 0, 1], [0, 0, 0]]  # done, +1 reward, kill and win of game 0 on its 3rd step
    r1 = tr.records(window(end0, end0, end0, end0))
    assert r1.shape == (1, 6)
    assert r1[0].tolist() == pytest.approx([1.0, 1.0, 0.0, 3.0, 1.0, gamma**2])
    # next window: game 0's new episode ends at once with -1, game 1 ends at its 5th step with -1
    r2 = tr.records(window([[1, 0], [0, 1]], [[-1, 0], [0, -1]], [[0, 0], [0, 0]], [[-1, 0], [0, -1]]))
    assert r2[:, 3].tolist() == [1.0, 5.0]
    assert r2[:, 4].tolist() == [0.0, 0.0]
    assert r2[:, 5].tolist() == pytest.approx([-1.0, -(gamma**4)])


def test_bomb_rate_policy_bomb_prob_and_eval_row():
    m = Metrics(10)
    rec = np.zeros((0, 6))
    m.add_update(False, 100, {"objective": 1.0, "bombs": 10}, rec)
    m.add_update(False, 100, {"objective": 3.0, "bombs": 30}, rec)
    m.add_update(True, 50, {"imitation": 0.5, "bombs": 5, "policy_bomb_prob": 0.25}, rec)
    row = m.row(250, 0, 3, 1.0, 10.0)
    assert list(row) == COLUMNS
    assert row["train/bomb_rate"] == pytest.approx(0.2) and row["demo/bomb_rate"] == pytest.approx(0.1)
    assert row["demo/policy_bomb_prob"] == 0.25 and row["loss/objective"] == 2.0
    again = m.row(250, 0, 3, 2.0, 0.0)  # nothing new since: the rates are empty
    assert math.isnan(again["train/bomb_rate"]) and math.isnan(again["demo/policy_bomb_prob"])
    summary = {"games": 4, "W": 1, "mean_reward": -0.5, "ci95": [-1.2, 0.2]}
    ev = m.eval_row({"frames": 250, "episodes": 7, "updates": 3, "wall_s": 2.5}, {"greedy": summary})
    assert ev["eval/greedy_win_rate"] == 0.25 and ev["eval/greedy_ci_lo"] == -1.2 and ev["frames"] == 250
    assert ev["train/frames"] == 200 and ev["demo/frames"] == 50
    assert math.isnan(ev["eval/sample_reward_mean"]) and math.isnan(ev["train/reward_mean"])


def test_adam_step_sizes_per_layer():
    torch.manual_seed(0)
    model = make_actor_critic().share_memory()
    layers = layer_parameters(model)
    assert list(layers) == ["conv1", "conv2", "conv3", "conv4", "dense", "policy", "value"]
    assert sum(len(v) for v in layers.values()) == len(list(model.parameters()))  # every parameter, once
    assert metric_columns(layers) == COLUMNS
    opt = SharedAdam(model.parameters(), lr=1e-3, eps=1e-5)
    assert all(math.isnan(v) for v in adam_step_sizes(opt, layers).values())  # no step yet
    obs = TensorDict(observation=torch.rand(4, 28, 8, 8), batch_size=[4])
    td = model(obs)
    (td["logits"].sum() + td["state_value"].sum()).backward()
    before = [p.detach().clone() for p in model.parameters()]
    opt.step()
    sizes = adam_step_sizes(opt, layers)
    # after one step m_hat = g and v_hat = g^2: |m_hat| / (sqrt(v_hat) + eps) is ~1 wherever the gradient is
    # not tiny, and the mean step size equals the parameters' mean change in units of lr
    for name, params in layers.items():
        idx = [i for i, p in enumerate(model.parameters()) if any(p is q for q in params)]
        moved = sum(float((list(model.parameters())[i].detach() - before[i]).abs().sum()) for i in idx)
        n = sum(p.numel() for p in params)
        assert sizes[name] == pytest.approx(moved / n / 1e-3, rel=1e-3), name
        assert 0 < sizes[name] <= 1.0


def test_explained_variance_on_a_hand_made_case():
    targets = torch.tensor([1.0, 2.0, 3.0, 4.0])
    # residuals 0, 0, 0, -2 -> Var 0.75; Var(targets) 1.25: EV = 1 - 0.75 / 1.25 = 0.4
    values = torch.tensor([1.0, 2.0, 3.0, 6.0])
    assert explained_variance(values, targets) == pytest.approx(0.4)
    assert explained_variance(targets.clone(), targets) == pytest.approx(1.0)
    assert explained_variance(torch.full((4,), 2.5), targets) == pytest.approx(0.0)  # the targets' mean
    assert explained_variance(values[:, None], targets[:, None]) == pytest.approx(0.4)  # [N, 1] like the critic's
    # constant targets: nothing to explain, NaN and no error
    assert math.isnan(explained_variance(values, torch.ones(4)))
    assert math.isnan(explained_variance(torch.ones(1), torch.ones(1)))


def test_a3c_loss_logs_the_critics_explained_variance_and_metrics_carry_health_columns():
    torch.manual_seed(0)
    model = make_actor_critic({"compute_dtype": "float32"})
    losses = make_a3c_losses(model, {"gamma": 0.99})
    B, T = 3, 5
    g = torch.Generator().manual_seed(1)
    term = torch.zeros(B, T, 1, dtype=torch.bool)
    term[:, -1] = True
    batch = TensorDict(
        {
            "observation": torch.rand(B, T, 28, 8, 8, generator=g),
            "action": torch.randint(0, 6, (B, T), generator=g),
            "next": {
                "observation": torch.rand(B, T, 28, 8, 8, generator=g),
                "reward": torch.randn(B, T, 1, generator=g),
                "done": term.clone(),
                "terminated": term,
                "truncated": torch.zeros_like(term),
            },
        },
        batch_size=[B, T],
    )
    _, logs = a3c_loss(losses, batch, is_demo=False)
    with torch.no_grad():
        v = model.get_value_operator()(batch.copy())["state_value"]
        r = batch["next", "reward"]
        target = torch.zeros_like(r)
        acc = torch.zeros(B, 1)
        for t in reversed(range(T)):  # every window ends in a termination: plain discounted returns
            acc = r[:, t] + 0.99 * acc
            target[:, t] = acc
    assert logs["explained_variance"] == pytest.approx(explained_variance(v, target), rel=1e-4, abs=1e-5)
    for col in ("explained_variance", "collect_s", "loss_s", "push_s"):
        assert f"loss/{col}" in COLUMNS and f"demo/loss_{col}" in COLUMNS
    m = Metrics(10)
    m.add_update(False, 15, {**logs, "collect_s": 0.2, "loss_s": 0.1, "push_s": 0.01}, np.zeros((0, 6)))
    m.add_update(True, 15, {"collect_s": 1.0, "explained_variance": -0.5}, np.zeros((0, 6)))
    row = m.row(30, 0, 2, 1.0, 30.0)
    assert row["loss/explained_variance"] == logs["explained_variance"] and row["loss/collect_s"] == 0.2
    assert row["demo/loss_collect_s"] == 1.0 and row["demo/loss_explained_variance"] == -0.5
    assert math.isnan(row["demo/loss_push_s"])
