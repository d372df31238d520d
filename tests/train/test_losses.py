"""The A3C / PI-A3C losses: imitation term, n-step targets, and the trunk-once path against plain A2CLoss."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Categorical as CategoricalSpec
from torchrl.modules import ActorValueOperator, ProbabilisticActor, ValueOperator
from torchrl.objectives import A2CLoss, ValueEstimators

from pomrl.models import make_actor_critic
from pomrl.objectives import PlannerImitationLoss, a3c_loss, make_a3c_losses, next_state_values


class FirstCell(nn.Module):
    """hidden = the first row of plane 0 (8 numbers): lets a test dictate V(s) = observation[..., 0, 0, 0]."""

    def forward(self, obs):
        return obs[..., 0, 0, :]


def make_probe_model() -> ActorValueOperator:
    """A tiny ActorValueOperator whose value is exactly observation[..., 0, 0, 0] and logits hidden[:6]."""
    common = TensorDictModule(FirstCell(), in_keys=["observation"], out_keys=["hidden"])
    logits = nn.Linear(8, 6, bias=False)
    value = nn.Linear(8, 1, bias=False)
    with torch.no_grad():
        logits.weight.zero_()
        logits.weight[:, :6] = torch.eye(6)
        value.weight.zero_()
        value.weight[0, 0] = 1.0
    head = ProbabilisticActor(
        TensorDictModule(logits, in_keys=["hidden"], out_keys=["logits"]),
        in_keys=["logits"],
        distribution_class=torch.distributions.Categorical,
        spec=CategoricalSpec(6),
    )
    return ActorValueOperator(common, head, ValueOperator(value, in_keys=["hidden"]))


def test_imitation_loss_is_mean_negative_log_prob_of_planner_action():
    logits = torch.tensor([[2.0, 0.0, 0.0, 0.0, 0.0, -1.0], [0.0, 1.0, 3.0, 0.0, 0.0, 0.0], [0.5] * 6])
    expert = torch.tensor([0, 1, 4])
    head = ProbabilisticActor(
        TensorDictModule(nn.Identity(), in_keys=["hidden"], out_keys=["logits"]),
        in_keys=["logits"],
        distribution_class=torch.distributions.Categorical,
        spec=CategoricalSpec(6),
    )
    td = TensorDict(hidden=logits, expert_action=expert, batch_size=[3])
    out = PlannerImitationLoss(head, coeff=1.0)(td)
    by_hand = [-(row[a] - math.log(sum(math.exp(x) for x in row))) for row, a in zip(logits.tolist(), expert)]
    assert out["loss_imitation"].item() == pytest.approx(sum(by_hand) / 3, rel=1e-6)
    # policy argmax agrees with the planner on rows 0 (0 = 0) and 2 (ties resolve to 0, expert 4: no)
    assert out["imitation_agreement"].item() == pytest.approx(1 / 3)
    # the weight multiplies the loss; a mask keeps only the marked rows
    assert PlannerImitationLoss(head, coeff=2.5)(td)["loss_imitation"].item() == pytest.approx(
        2.5 * sum(by_hand) / 3, rel=1e-6
    )
    masked = PlannerImitationLoss(head)
    masked.set_keys(mask="is_demo")
    td["is_demo"] = torch.tensor([False, True, True])
    assert masked(td)["loss_imitation"].item() == pytest.approx((by_hand[1] + by_hand[2]) / 2, rel=1e-6)
    td["is_demo"] = torch.zeros(3, dtype=torch.bool)
    assert masked(td)["loss_imitation"].item() == 0.0


def test_imitation_loss_rejects_float_expert_actions():
    head = make_actor_critic().get_policy_operator()
    td = TensorDict(observation=torch.rand(2, 28, 8, 8), expert_action=torch.zeros(2), batch_size=[2])
    with pytest.raises(ValueError, match="expert_action"):
        PlannerImitationLoss(head)(td)


def window(values_now, values_next, rewards, terminated, truncated):
    """A [1, T] batch whose V(s_t) = values_now[t] and V(s'_t) = values_next[t] under the probe model."""
    T = len(rewards)
    obs = torch.zeros(1, T, 28, 8, 8)
    nobs = torch.zeros(1, T, 28, 8, 8)
    obs[0, :, 0, 0, 0] = torch.tensor(values_now)
    nobs[0, :, 0, 0, 0] = torch.tensor(values_next)
    term = torch.tensor(terminated).view(1, T, 1)
    trunc = torch.tensor(truncated).view(1, T, 1)
    return TensorDict(
        {
            "observation": obs,
            "action": torch.zeros(1, T, dtype=torch.long),
            "next": {
                "observation": nobs,
                "reward": torch.tensor(rewards, dtype=torch.float32).view(1, T, 1),
                "done": term | trunc,
                "terminated": term,
                "truncated": trunc,
            },
        },
        batch_size=[1, T],
    )


def test_n_step_targets_match_hand_computation():
    g = 0.9
    # steps 0..7: episode A ends (terminated) at t=2, episode B is truncated at t=4 (bootstrap from its true next
    # state, value 7), episode C runs to the window end at t=7 (bootstrap from V(s'_7) = 5).
    v = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    # next-state values: the following row's value, except at episode ends (t=2 terminal: ignored; t=4
    # truncated: 7.0) and the window end (5.0)
    vn = [0.2, 0.3, 99.0, 0.5, 7.0, 0.7, 0.8, 5.0]
    r = [0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.5, 0.0]
    term = [False, False, True, False, False, False, False, False]
    trunc = [False, False, False, False, True, False, False, False]
    batch = window(v, vn, r, term, trunc)
    losses = make_a3c_losses(make_probe_model(), {"gamma": g})
    values = torch.tensor(v).view(1, 8, 1)
    nv = next_state_values(losses, losses.trunk(batch.copy()), values)
    assert nv.view(-1).tolist() == pytest.approx([0.2, 0.3, 0.0, 0.5, 7.0, 0.7, 0.8, 5.0])
    # the n-step returns by hand
    R = [0.0] * 8
    R[7] = r[7] + g * 5.0
    R[6] = r[6] + g * R[7]
    R[5] = r[5] + g * R[6]
    R[4] = r[4] + g * 7.0
    R[3] = r[3] + g * R[4]
    R[2] = r[2]
    R[1] = r[1] + g * R[2]
    R[0] = r[0] + g * R[1]
    targets = TensorDict(
        {"state_value": values, "next": {"state_value": nv, **batch["next"].select("reward", "done", "terminated")}},
        batch_size=[1, 8],
    )
    losses.estimator(targets)
    assert targets["value_target"].view(-1).tolist() == pytest.approx(R, rel=1e-6)
    assert targets["advantage"].view(-1).tolist() == pytest.approx([a - b for a, b in zip(R, v)], rel=1e-6)
    # and the critic loss of the full update is value_coeff * mean((R - V)^2)
    _, logs = a3c_loss(losses, batch, is_demo=False)
    assert logs["critic"] == pytest.approx(0.5 * sum((a - b) ** 2 for a, b in zip(R, v)) / 8, rel=1e-5)


def random_window(B=3, T=6, seed=0):
    g = torch.Generator().manual_seed(seed)
    term = torch.rand(B, T, 1, generator=g) < 0.15
    trunc = (torch.rand(B, T, 1, generator=g) < 0.1) & ~term
    return TensorDict(
        {
            "observation": torch.rand(B, T, 28, 8, 8, generator=g),
            "action": torch.randint(0, 6, (B, T), generator=g),
            "expert_action": torch.randint(0, 6, (B, T), generator=g),
            "next": {
                "observation": torch.rand(B, T, 28, 8, 8, generator=g),
                "reward": torch.randn(B, T, 1, generator=g),
                "done": term | trunc,
                "terminated": term,
                "truncated": trunc,
            },
        },
        batch_size=[B, T],
    )


def fit_on_batch(losses, batch, params, steps: int, lr: float, is_demo: bool = False) -> dict:
    """``steps`` Adam steps (learning rate ``lr``, on ``params``) of ``a3c_loss(losses, batch)`` on one fixed batch;
    returns the logs of the last step (computed before that step's update)."""
    opt = torch.optim.Adam(params, lr=lr)
    for _ in range(steps):
        opt.zero_grad()
        loss, logs = a3c_loss(losses, batch, is_demo=is_demo)
        loss.backward()
        opt.step()
    return logs


@pytest.mark.parametrize("critic", ["shared", "separate"])
@pytest.mark.parametrize("with_truncation", [False, True])
def test_trunk_once_update_matches_plain_a2c_loss(with_truncation, critic):
    """Our update (trunk once, values reused) gives the gradients of A2CLoss + TD1 on the full actor/critic,
    with the paper's shared trunk and with a critic of its own (model.critic)."""
    torch.manual_seed(0)
    model = make_actor_critic({"compute_dtype": "float32", "critic": critic})  # bf16 rounds per batch size
    batch = random_window()
    if not with_truncation:
        batch["next", "done"] = batch["next", "terminated"].clone()
    # make V(s_{t+1}) consistent with the next row (an env's next observation is the next row's observation
    # unless the episode ended), so that both paths see the same data
    obs, nobs = batch["observation"], batch["next", "observation"]
    nobs[:, :-1] = torch.where(batch["next", "done"][:, :-1, :, None, None], nobs[:, :-1], obs[:, 1:])

    losses = make_a3c_losses(model, {"gamma": 0.99})
    model.zero_grad()
    loss, _ = a3c_loss(losses, batch, is_demo=False)
    loss.backward()
    ours = [p.grad.clone() for p in model.parameters()]

    plain = A2CLoss(
        model.get_policy_operator(),
        model.get_value_operator(),
        entropy_coeff=0.01,
        critic_coeff=0.5,
        loss_critic_type="l2",
    )
    plain.make_value_estimator(ValueEstimators.TD1, gamma=0.99)
    model.zero_grad()
    out = plain(batch.copy())
    (out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]).backward()
    for a, b in zip(ours, [p.grad for p in model.parameters()]):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)
    assert loss.item() == pytest.approx((out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]).item())


def test_demo_update_adds_imitation_and_flag_drops_a3c_terms():
    torch.manual_seed(0)
    model = make_actor_critic()
    batch = random_window()
    losses = make_a3c_losses(model)
    total, logs = a3c_loss(losses, batch, is_demo=True)
    assert set(logs) >= {"objective", "critic", "entropy_bonus", "imitation", "imitation_agreement"}
    expected = logs["objective"] + logs["critic"] + logs["entropy_bonus"] + logs["imitation"]
    assert total.item() == pytest.approx(expected, rel=1e-5)
    only_pi = make_a3c_losses(model, {"a3c_loss_on_demo": False})
    total2, logs2 = a3c_loss(only_pi, batch, is_demo=True)
    assert set(logs2) == {"imitation", "imitation_agreement", "policy_bomb_prob"}
    probs = torch.softmax(model.get_policy_operator()(batch.copy())["logits"], -1)
    assert logs2["policy_bomb_prob"] == pytest.approx(probs[..., 5].mean().item(), rel=1e-5)
    assert total2.item() == pytest.approx(logs["imitation"], rel=1e-5)
    # imitation alone pushes the policy towards the planner's actions
    lg = fit_on_batch(only_pi, batch, model.parameters(), steps=40, lr=1e-3, is_demo=True)
    assert lg["imitation"] < logs["imitation"] * 0.5


def test_a_separate_critic_shares_no_parameter_with_the_policy_and_no_gradient_crosses():
    """model.critic=separate: the critic's loss moves only the value operator's own trunk and head, and the
    policy, entropy and imitation terms move none of them; the paper's shared trunk gets both."""
    torch.manual_seed(0)
    model = make_actor_critic({"compute_dtype": "float32", "critic": "separate"})
    critic = {id(p) for p in model.get_value_head().parameters()}
    policy = {id(p) for p in model.get_policy_operator().parameters()}
    assert not critic & policy and critic | policy == {id(p) for p in model.parameters()}
    assert len(critic) == len(policy)  # the same trunk layers, one output row against six
    batch = random_window()
    critic_alone, no_critic = {"policy_coeff": 0.0, "entropy_coeff": 0.0}, {"value_coeff": 0.0}
    for opts, is_demo, moved in ((critic_alone, False, critic), (no_critic, True, policy)):  # demo: + imitation
        model.zero_grad(set_to_none=True)
        loss, _ = a3c_loss(make_a3c_losses(model, opts), batch, is_demo=is_demo)
        loss.backward()
        got = {id(p) for p in model.parameters() if p.grad is not None and p.grad.abs().sum() > 0}
        assert got == moved
    shared = make_actor_critic({"compute_dtype": "float32"})
    shared.zero_grad(set_to_none=True)
    loss, _ = a3c_loss(make_a3c_losses(shared, critic_alone), batch, is_demo=False)
    loss.backward()
    assert shared.module[0].module.layers[-2].weight.grad.abs().sum() > 0  # the critic trains the paper's trunk
    with pytest.raises(ValueError, match="model.critic must be one of"):
        make_actor_critic({"critic": "twin"})


@pytest.mark.parametrize("is_demo", [False, True])
def test_critic_only_update_trains_the_value_head_alone_with_the_full_losss_critic_gradient(is_demo):
    """``critic_only`` (algo.critic_warmup_frames): the loss is the critic term, the value head gets the same
    gradient as from the full loss (the policy terms never reach it), the trunk and policy head get none."""
    torch.manual_seed(0)
    model = make_actor_critic({"compute_dtype": "float32"})
    batch = random_window()
    losses = make_a3c_losses(model, {"a3c_loss_on_demo": False} if is_demo else None)
    value_params = set(map(id, model.get_value_head().parameters()))
    model.zero_grad(set_to_none=True)
    full, full_logs = a3c_loss(make_a3c_losses(model), batch, is_demo=False)
    full.backward()
    full_grads = {id(p): p.grad.clone() for p in model.parameters()}
    model.zero_grad(set_to_none=True)
    loss, logs = a3c_loss(losses, batch, is_demo=is_demo, critic_only=True)
    assert loss.item() == pytest.approx(logs["critic"]) == pytest.approx(full_logs["critic"])
    assert "imitation" not in logs and logs["objective"] == pytest.approx(full_logs["objective"])
    loss.backward()
    for p in model.parameters():
        if id(p) in value_params:
            torch.testing.assert_close(p.grad, full_grads[id(p)])
        else:
            assert p.grad is None
    assert len(value_params) == 2  # the value head's weight and bias


def test_bfloat16_trunk_is_close_to_float32_and_keeps_float32_outputs():
    torch.manual_seed(0)
    f32 = make_actor_critic({"compute_dtype": "float32"})
    bf16 = make_actor_critic({"compute_dtype": "bfloat16"})
    bf16.load_state_dict(f32.state_dict())  # same parameters, same state-dict keys
    td = random_window().select("observation")
    a, b = f32(td.copy()), bf16(td.copy())
    assert b["hidden"].dtype == b["logits"].dtype == b["state_value"].dtype == torch.float32
    torch.testing.assert_close(b["logits"], a["logits"], atol=0.05, rtol=0.05)
    torch.testing.assert_close(b["state_value"], a["state_value"], atol=0.05, rtol=0.05)
    loss, _ = a3c_loss(make_a3c_losses(bf16), random_window(), is_demo=True)
    loss.backward()
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in bf16.parameters())


def test_a3c_update_path_learns_a_bandit():
    """The worker's acting + update path (ActingPolicy, collect_window, a3c_loss, Adam) finds the rewarded arm."""
    from tensordict.nn import InteractionType, set_interaction_type
    from train_helpers import make_bandit_env

    from pomrl.a3c.worker import collect_window, step_keys
    from pomrl.models import ActingPolicy

    torch.manual_seed(0)
    env = make_bandit_env(16, good_action=2)
    model = make_actor_critic({"compute_dtype": "float32"})
    losses = make_a3c_losses(model)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    policy = ActingPolicy(model)
    root, nxt = step_keys(False, False)
    keys = root + [("next", k) for k in nxt]
    td = env.reset()
    for _ in range(60):
        with torch.no_grad():
            batch, td = collect_window(env, policy, td, 5, keys)
        loss, _ = a3c_loss(losses, batch, is_demo=False)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad(), set_interaction_type(InteractionType.DETERMINISTIC):
        greedy = policy(env.reset())["action"]
    assert (greedy == 2).all()
    assert batch["next", "reward"].mean() > 0.5  # the sampled actions are mostly the good arm by now


def test_auto_compute_dtype_needs_native_bf16_flags():
    from pomrl.models.actor_critic import cpu_has_native_bf16

    emulated = "processor\t: 0\nflags\t\t: fpu sse avx2 avx512f avx512bw avx512vl\n"
    assert not cpu_has_native_bf16(emulated)  # AVX512 alone: oneDNN emulates bf16, slower than float32
    assert cpu_has_native_bf16(emulated.replace("avx512vl", "avx512vl avx512_bf16"))
    assert cpu_has_native_bf16(emulated.replace("avx512vl", "avx512vl amx_bf16 amx_tile"))
    assert not cpu_has_native_bf16("")
