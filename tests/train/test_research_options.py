"""The mcts research options in training: config validation, the planner mask in the imitation loss, and one
demonstrator window through the worker's pieces with every option on."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from train_helpers import compose_cfg

from pomrl.a3c.config import validate_train_config
from pomrl.a3c.factories import make_demonstrator, make_worker_env
from pomrl.a3c.metrics import DEMO_LOSSES
from pomrl.a3c.worker import collect_window, step_keys
from pomrl.agents import MEMORY_SIZE
from pomrl.agents.safe_random import safe_action_mask
from pomrl.models import make_actor_critic
from pomrl.objectives import a3c_loss, make_a3c_losses


def test_defaults_are_the_papers_and_bad_values_are_one_line_errors():
    cfg = compose_cfg()
    validate_train_config(cfg)
    demo = cfg["demo"]
    assert (demo["trigger"], demo["budget"], demo["action_filter"], demo["opponent_model"]) == (
        "always",
        "fixed",
        "none",
        "random",
    )
    assert cfg["model"]["action_filter"] == "none"
    assert set(compose_cfg("demo=none")["demo"]) == set(demo)  # none.yaml keeps the same keys
    validate_train_config(
        compose_cfg(
            "demo.trigger=danger",
            "demo.budget=adaptive",
            "demo.opponent_model=learned",
            "demo.action_filter=safe",
            "model.action_filter=safe",
        )
    )
    for overrides, message in [
        (["demo.trigger=sometimes"], "demo.trigger must be one of always | danger"),
        (["demo.acting=teacher"], "demo.acting must be one of planner | learner"),
        (["demo.planner=oracle"], "demo.planner must be one of uct | safe_random"),
        (["demo.budget=lots"], "demo.budget must be one of fixed | adaptive"),
        (["demo.adaptive_ratio=0.5"], "demo.adaptive_ratio must be >= 1"),
        (["demo.action_filter=maybe"], "demo.action_filter must be one of none | safe"),
        (["demo.opponent_model=oracle"], "demo.opponent_model must be one of"),
        (["demo.opp_model_lr=0"], "demo.opp_model_lr must be > 0"),
        (["model.action_filter=maybe"], "model.action_filter must be one of"),
        (["model.action_filter=safe"], "needs demo.action_filter=safe"),
    ]:
        with pytest.raises(ValueError, match=message) as e:
            validate_train_config(compose_cfg(*overrides))
        assert "\n" not in str(e.value)
    validate_train_config(compose_cfg("model.action_filter=safe", "k=0", "algo=a3c"))  # no demonstrator: fine
    assert {"planner_share", "rollouts_mean", "rollouts_p90", "opp_model_acc"} <= set(DEMO_LOSSES)


def test_the_planner_mask_reaches_the_imitation_loss():
    """With ``imitation_mask="planner_step"`` only planner rows count: rewriting the expert action of the other
    rows changes nothing, and the loss equals the one on the planner rows alone."""
    torch.manual_seed(0)
    model = make_actor_critic({"compute_dtype": "float32"})
    B, T = 3, 4
    batch = TensorDict(
        {
            "observation": torch.rand(B, T, 28, 8, 8),
            "expert_action": torch.randint(0, 6, (B, T)),
            "planner_step": torch.rand(B, T) < 0.5,
        },
        [B, T],
    )
    batch["planner_step"][0, 0] = True
    masked = make_a3c_losses(model, {"a3c_loss_on_demo": False}, imitation_mask="planner_step")
    plain = make_a3c_losses(model, {"a3c_loss_on_demo": False})
    _, logs = a3c_loss(masked, batch, is_demo=True)
    other = batch.clone()
    shifted = (other["expert_action"] + 1) % 6
    other["expert_action"] = torch.where(other["planner_step"], other["expert_action"], shifted)
    assert a3c_loss(masked, other, is_demo=True)[1]["imitation"] == pytest.approx(logs["imitation"], rel=1e-6)
    assert a3c_loss(plain, other, is_demo=True)[1]["imitation"] != pytest.approx(logs["imitation"], rel=1e-3)
    rows = batch[batch["planner_step"]].unsqueeze(0)  # [1, n] planner rows only
    assert a3c_loss(plain, rows, is_demo=True)[1]["imitation"] == pytest.approx(logs["imitation"], rel=1e-5)


def test_one_demonstrator_window_with_every_option_on():
    """A demonstrator worker's window (the worker's own pieces, no processes): danger trigger, adaptive budget,
    learned opponent model (against SimpleAgent), safe filters in the tree and the policy."""
    cfg = compose_cfg(
        "opp=simple",
        "rollouts=8",
        "env.num_envs=4",
        "algo.t_max=6",
        "demo.trigger=danger",
        "demo.budget=adaptive",
        "demo.opponent_model=learned",
        "demo.action_filter=safe",
        "model.action_filter=safe",
        "model.compute_dtype=float32",
    )
    validate_train_config(cfg)
    env = make_worker_env(cfg, 4, seed=3)
    model = make_actor_critic(cfg["model"])
    demo = make_demonstrator(cfg, 5, model)
    losses = make_a3c_losses(model, cfg["algo"], imitation_mask="planner_step")
    root, nxt = step_keys(False, True, safe=True, extra=demo.window_keys())
    assert {"safe_mask", "planner_step", "mcts_rollouts", "state", "seat"} <= set(root) and "opponent_action" in nxt
    td = env.reset()
    logs_seen = []
    for _ in range(3):
        with torch.no_grad():
            batch, td = collect_window(env, demo, td, 6, root + [("next", k) for k in nxt])
        loss, logs = a3c_loss(losses, batch, is_demo=True)
        assert torch.isfinite(loss)
        logs.update(demo.window_logs(batch))
        logs_seen.append(logs)
    assert batch.shape == (4, 6)
    planner = batch["planner_step"]
    assert torch.all(batch["mcts_rollouts"][~planner] == 0) and torch.all(batch["mcts_rollouts"][planner] >= 1)
    # every action taken (planner or policy) is in the safe mask of its state
    mem, want = np.zeros(MEMORY_SIZE, dtype=np.int16), np.zeros(6, dtype=np.bool_)
    for s, q, a, m in zip(
        batch["state"].reshape(-1, batch["state"].shape[-1]).numpy(),
        batch["seat"].reshape(-1).numpy(),
        batch["action"].reshape(-1).numpy(),
        batch["safe_mask"].reshape(-1, 6).numpy(),
    ):
        safe_action_mask(s, q, mem, want)
        assert np.array_equal(m, want) and want[a]
    for logs in logs_seen:
        assert 0.0 <= logs["planner_share"] <= 1.0 and 0.0 <= logs["opp_model_acc"] <= 1.0
    assert logs_seen[-1]["planner_share"] == pytest.approx(float(planner.float().mean()))
    assert not np.array_equal(demo.learner.weights, make_demonstrator(cfg, 5, model).learner.weights)  # it trained


def test_a_learner_acting_demonstrator_window_carries_policy_actions_planner_labels_and_the_hinge():
    """``demo.acting=learner`` with the hinge (``algo.safety_margin``) on an unfiltered model: the window's actions
    are the policy's samples, its labels the planner's searches on those very states, and the loss has the A3C,
    imitation and hinge terms."""
    from pomrl.a3c.factories import needs_safe_mask

    cfg = compose_cfg(
        "opp=simple",
        "rollouts=8",
        "env.num_envs=4",
        "algo.t_max=6",
        "demo.acting=learner",
        "demo.opponent_model=simple",
        "demo.action_filter=safe",
        "algo.safety_coeff=1.0",
        "algo.safety_margin=10.0",
        "model.compute_dtype=float32",
    )
    validate_train_config(cfg)
    assert needs_safe_mask(cfg)
    env = make_worker_env(cfg, 4, seed=3)
    model = make_actor_critic(cfg["model"])
    demo = make_demonstrator(cfg, 5, model)
    assert demo.acting == "learner" and demo.actor is not None
    losses = make_a3c_losses(model, cfg["algo"])
    root, nxt = step_keys(False, True, safe=True, extra=demo.window_keys())
    td = env.reset()
    with torch.no_grad():
        batch, td = collect_window(env, demo, td, 6, root + ["actor_action"] + [("next", k) for k in nxt])
    assert torch.equal(batch["action"], batch["actor_action"])  # the learner played every step
    assert batch["planner_step"].all() and torch.all(batch["mcts_rollouts"] == 8)
    # the planner searched with its root filter: every label is safe in its state, the played action need not be
    assert torch.all(batch["safe_mask"].gather(-1, batch["expert_action"].unsqueeze(-1)))
    loss, logs = a3c_loss(losses, batch, is_demo=True)
    assert torch.isfinite(loss) and {"objective", "imitation", "safety", "unsafe_mass"} <= set(logs)
    # the first steps of a game rarely have an unsafe action: mark Bomb unsafe everywhere, and the hinge is on
    batch.set("safe_mask", batch["safe_mask"].clone().index_fill_(-1, torch.tensor([5]), False))
    loss2, logs2 = a3c_loss(losses, batch, is_demo=True)
    assert logs2["safety"] > 0 and logs2["unsafe_mass"] > 0  # an untrained network does not hold a margin of 10
    assert loss2.item() == pytest.approx(loss.item() - logs["safety"] + logs2["safety"], rel=1e-5)


def test_the_safe_random_labeller_reaches_the_window_through_the_variant():
    """``variant=hinge_pi_safe_random`` (``demo.planner=safe_random``): the factory's demonstrator runs no search,
    the learner plays, and every label is one of the safe actions of its state; the loss has its imitation term."""
    cfg = compose_cfg(
        "variant=hinge_pi_safe_random", "opp=static", "env.num_envs=4", "algo.t_max=6", "model.compute_dtype=float32"
    )
    validate_train_config(cfg)
    env = make_worker_env(cfg, 4, seed=3)
    model = make_actor_critic(cfg["model"])
    demo = make_demonstrator(cfg, 5, model)
    assert demo.planner == "safe_random" and demo.acting == "learner"
    losses = make_a3c_losses(model, cfg["algo"])
    root, nxt = step_keys(False, True, safe=True, extra=demo.window_keys())
    td = env.reset()
    with torch.no_grad():
        batch, td = collect_window(env, demo, td, 6, root + ["actor_action"] + [("next", k) for k in nxt])
    assert torch.equal(batch["action"], batch["actor_action"]) and batch["planner_step"].all()
    assert torch.all(batch["mcts_rollouts"] == 0)  # no search
    assert torch.all(batch["safe_mask"].gather(-1, batch["expert_action"].unsqueeze(-1)))
    loss, logs = a3c_loss(losses, batch, is_demo=True)
    assert torch.isfinite(loss) and logs["imitation"] > 0
