"""algo.imitation_target: the planner's action (paper), the root's visit distribution, or a softmax of the root's
mean values, each against a hand computation; temperature; gradients; bad values."""

from __future__ import annotations

import math
import re

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Categorical as CategoricalSpec
from torchrl.modules import MaskedCategorical, ProbabilisticActor
from train_helpers import compose_cfg

from pomrl.a3c.config import validate_train_config
from pomrl.a3c.worker import step_keys
from pomrl.models import make_actor_critic
from pomrl.objectives import PlannerImitationLoss, a3c_loss, loss_options, make_a3c_losses

LOGITS = [
    [2.0, 0.0, 0.5, -1.0, 0.0, 0.3],
    [0.0, 1.0, 3.0, 0.0, -2.0, 0.0],
    [0.5, 0.1, -0.4, 0.2, 0.9, 0.0],
    [1.0, -1.0, 0.0, 0.0, 2.0, 0.5],
]
EXPERT = [0, 2, 4, 1]
# row 2: action 5 never visited; row 3 ties between actions 1 and 4 at the top
VISITS = [[40.0, 20.0, 5.0, 5.0, 3.0, 2.0], [1.0, 1.0, 60.0, 1.0, 10.0, 2.0], [10.0, 5.0, 5.0, 5.0, 50.0, 0.0]]
VISITS.append([5.0, 30.0, 5.0, 5.0, 30.0, 0.0])
# the never-visited actions hold a large value: it must not count (an unvisited action has no estimate)
VALUES = [[0.2, -0.1, 0.0, -0.5, 0.1, 0.3], [-0.2, 0.0, 0.6, -1.0, 0.1, 0.0], [0.1, 0.0, -0.3, 0.2, 0.5, 9.0]]
VALUES.append([0.0, 0.4, -0.2, 0.1, 0.4, 9.0])


def identity_head(masked: bool = False) -> ProbabilisticActor:
    """A policy head whose logits are its input ``hidden`` (optionally masked by ``action_mask``)."""
    keys = {"logits": "logits", "mask": "action_mask"} if masked else ["logits"]
    return ProbabilisticActor(
        TensorDictModule(nn.Identity(), in_keys=["hidden"], out_keys=["logits"]),
        in_keys=keys,
        distribution_class=MaskedCategorical if masked else torch.distributions.Categorical,
        spec=CategoricalSpec(6),
    )


def batch(rows=slice(None)) -> TensorDict:
    return TensorDict(
        hidden=torch.tensor(LOGITS)[rows],
        expert_action=torch.tensor(EXPERT)[rows],
        mcts_visits=torch.tensor(VISITS)[rows],
        mcts_values=torch.tensor(VALUES)[rows],
        batch_size=[len(LOGITS[rows])],
    )


def log_softmax(row):
    z = math.log(sum(math.exp(x) for x in row))
    return [x - z for x in row]


def visits_target(visits, t):
    if t == 0:
        top = max(visits)
        return [1.0 / visits.count(top) if v == top else 0.0 for v in visits]
    w = [v ** (1.0 / t) if v > 0 else 0.0 for v in visits]
    return [x / sum(w) for x in w]


def values_target(values, visits, t):
    seen = [q for q, n in zip(values, visits) if n > 0]
    if t == 0:
        top = max(seen)
        k = sum(1 for q, n in zip(values, visits) if n > 0 and q == top)
        return [1.0 / k if n > 0 and q == top else 0.0 for q, n in zip(values, visits)]
    w = [math.exp(q / t) if n > 0 else 0.0 for q, n in zip(values, visits)]
    return [x / sum(w) for x in w]


def cross_entropy(p, logits):
    return -sum(pa * la for pa, la in zip(p, log_softmax(logits)) if pa > 0)


def entropy(p):
    return -sum(x * math.log(x) for x in p if x > 0)


def by_hand(target, t, rows=range(4)):
    loss, ent = [], []
    for i in rows:
        if target == "action":
            p = [1.0 if a == EXPERT[i] else 0.0 for a in range(6)]
        elif target == "visits":
            p = visits_target(VISITS[i], t)
        else:
            p = values_target(VALUES[i], VISITS[i], t)
        loss.append(cross_entropy(p, LOGITS[i]))
        ent.append(entropy(p))
    return sum(loss) / len(loss), sum(ent) / len(ent)


@pytest.mark.parametrize(
    "target, t", [("action", 1.0), ("visits", 1.0), ("visits", 0.5), ("visits", 0.0), ("values", 1.0), ("values", 0.2)]
)
def test_each_target_matches_a_hand_computation(target, t):
    out = PlannerImitationLoss(identity_head(), coeff=2.0, target=target, temperature=t)(batch())
    loss, ent = by_hand(target, t)
    assert out["loss_imitation"].item() == pytest.approx(2.0 * loss, rel=1e-5)
    assert out["imitation_target_entropy"].item() == pytest.approx(ent, rel=1e-5, abs=1e-6)
    # agreement and nll always refer to the planner's action, whatever the target
    nll = sum(-log_softmax(LOGITS[i])[EXPERT[i]] for i in range(4)) / 4
    assert out["imitation_nll"].item() == pytest.approx(nll, rel=1e-5)
    agree = sum(max(range(6), key=lambda a: LOGITS[i][a]) == EXPERT[i] for i in range(4)) / 4
    assert out["imitation_agreement"].item() == pytest.approx(agree)


def test_visits_at_temperature_one_is_the_visit_distribution_and_unvisited_values_get_nothing():
    p = visits_target(VISITS[0], 1.0)
    assert p == pytest.approx([v / 75 for v in VISITS[0]])  # the root visits sum to the rollouts
    # the unvisited action of row 2 has Q = 9: left in, it would take almost all the mass
    out = PlannerImitationLoss(identity_head(), target="values", temperature=0.1)(batch(slice(2, 3)))
    assert out["loss_imitation"].item() == pytest.approx(by_hand("values", 0.1, [2])[0], rel=1e-5)
    counted = values_target(VALUES[2], [1.0] * 6, 0.1)  # as if the unvisited action had a value estimate
    assert abs(out["loss_imitation"].item() - cross_entropy(counted, LOGITS[2])) > 0.5


def test_temperature_sharpens_and_flattens_the_soft_targets():
    td = batch()
    for target in ("visits", "values"):
        ents = [
            PlannerImitationLoss(identity_head(), target=target, temperature=t)(td)["imitation_target_entropy"].item()
            for t in (0.0, 0.01, 0.5, 1.0, 4.0, 1000.0)
        ]
        assert all(a < b + 1e-6 for a, b in zip(ents, ents[1:])), (target, ents)
        # T = 0 is the argmax (ties split: row 3 has two top actions in both visits and values)
        assert ents[0] == pytest.approx(math.log(2) / 4, rel=1e-5)
        assert ents[1] == pytest.approx(ents[0], abs=1e-3)
        # T -> inf: uniform over the visited actions (rows 0, 1: 6; rows 2, 3: 5)
        assert ents[-1] == pytest.approx((2 * math.log(6) + 2 * math.log(5)) / 4, rel=1e-3)


def test_mask_and_unsearched_rows_are_left_out():
    td = batch()
    td["mcts_visits"][1] = 0.0  # a step the planner did not search: no soft target
    loss = PlannerImitationLoss(identity_head(), target="visits", temperature=1.0)
    out = loss(td)
    assert out["loss_imitation"].item() == pytest.approx(by_hand("visits", 1.0, [0, 2, 3])[0], rel=1e-5)
    loss.set_keys(mask="planner_step")
    td["planner_step"] = torch.tensor([True, True, False, True])
    assert loss(td)["loss_imitation"].item() == pytest.approx(by_hand("visits", 1.0, [0, 3])[0], rel=1e-5)
    td["planner_step"] = torch.zeros(4, dtype=torch.bool)
    assert loss(td)["loss_imitation"].item() == 0.0


def test_masked_policy_drops_target_mass_on_forbidden_actions():
    td = batch(slice(0, 1))
    td["action_mask"] = torch.tensor([[True, False, True, True, True, True]])  # action 1 holds 20/75 visits
    out = PlannerImitationLoss(identity_head(masked=True), target="visits", temperature=1.0)(td)
    assert math.isfinite(out["loss_imitation"].item())
    kept = [v if a != 1 else 0.0 for a, v in enumerate(VISITS[0])]
    p = [v / sum(kept) for v in kept]
    allowed = [x if a != 1 else -math.inf for a, x in enumerate(LOGITS[0])]
    z = math.log(sum(math.exp(x) for x in allowed if x > -math.inf))
    by_hand_ce = -sum(pa * (la - z) for pa, la in zip(p, allowed) if pa > 0)
    assert out["loss_imitation"].item() == pytest.approx(by_hand_ce, rel=1e-5)


@pytest.mark.parametrize("target", ["visits", "values"])
def test_gradients_reach_only_the_policy_path(target):
    model = make_actor_critic()
    losses = make_a3c_losses(model, {"imitation_target": target, "imitation_temperature": 0.5})
    n = 3
    visits = torch.tensor(VISITS[:n], requires_grad=True)
    values = torch.tensor(VALUES[:n], requires_grad=True)
    td = TensorDict(
        observation=torch.rand(n, 28, 8, 8),
        expert_action=torch.tensor(EXPERT[:n]),
        mcts_visits=visits,
        mcts_values=values,
        batch_size=[n],
    )
    hidden = losses.trunk(td.copy()).get("hidden")
    hidden.retain_grad()
    td["hidden"] = hidden
    losses.imitation(td)["loss_imitation"].backward()
    assert hidden.grad is not None and hidden.grad.abs().sum() > 0  # the policy head's input
    assert visits.grad is None and values.grad is None  # the targets are data
    assert all(p.grad is None for p in losses.value_head.parameters())
    assert all(p.grad is not None for p in model.get_policy_head().parameters())
    # the replay term (full policy operator on observations): the same holds
    model.zero_grad(set_to_none=True)
    losses.replay(td.exclude("hidden"))["loss_imitation"].backward()
    assert visits.grad is None and values.grad is None
    assert all(p.grad is None for p in losses.value_head.parameters())
    assert all(p.grad is not None for p in model.module[0].parameters())


def test_demo_update_logs_the_target_entropy_and_windows_keep_the_root_statistics():
    assert step_keys(False, True, True)[0][-2:] == ["mcts_visits", "mcts_values"]
    assert "mcts_visits" not in step_keys(False, True)[0] and "mcts_visits" not in step_keys(False, False, True)[0]
    model = make_actor_critic()
    b, t = 2, 3
    window = TensorDict(
        observation=torch.rand(b, t, 28, 8, 8),
        action=torch.zeros(b, t, dtype=torch.int64),
        expert_action=torch.tensor([[0, 2, 4], [1, 0, 2]]),
        mcts_visits=torch.tensor(VISITS[:3]).expand(b, t, 6).clone(),
        mcts_values=torch.tensor(VALUES[:3]).expand(b, t, 6).clone(),
        next=TensorDict(
            observation=torch.rand(b, t, 28, 8, 8),
            reward=torch.zeros(b, t, 1),
            done=torch.zeros(b, t, 1, dtype=torch.bool),
            terminated=torch.zeros(b, t, 1, dtype=torch.bool),
            batch_size=[b, t],
        ),
        batch_size=[b, t],
    )
    _, logs = a3c_loss(make_a3c_losses(model, {"imitation_target": "visits"}), window, is_demo=True)
    h = sum(entropy(visits_target(VISITS[i], 1.0)) for i in range(3)) / 3
    assert logs["imitation_target_entropy"] == pytest.approx(h, rel=1e-5)
    _, logs = a3c_loss(make_a3c_losses(model), window, is_demo=True)
    assert "imitation_target_entropy" not in logs  # the paper's target logs what it always did


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"target": "qvalues"}, "imitation_target must be action | visits | values, got 'qvalues'"),
        ({"target": "visits", "temperature": -0.5}, "imitation_temperature must be a finite number >= 0"),
        ({"target": "values", "temperature": float("nan")}, "imitation_temperature must be a finite number >= 0"),
        ({"target": "values", "temperature": "hot"}, "imitation_temperature must be a finite number >= 0"),
    ],
)
def test_bad_targets_and_temperatures_raise_one_line(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)) as e:
        PlannerImitationLoss(identity_head(), **kwargs)
    assert "\n" not in str(e.value)
    cfg = {"imitation_target": kwargs["target"], "imitation_temperature": kwargs.get("temperature", 1.0)}
    with pytest.raises(ValueError, match=re.escape("algo." + message)):
        loss_options(cfg)


@pytest.mark.parametrize(
    "override, message",
    [
        ("algo.imitation_target=visit", "algo.imitation_target must be action | visits | values, got 'visit'"),
        ("algo.imitation_temperature=-1", "algo.imitation_temperature must be a finite number >= 0, got -1"),
    ],
)
def test_train_config_validates_the_target(override, message):
    with pytest.raises(ValueError, match=re.escape(message)) as e:
        validate_train_config(compose_cfg(override))
    assert "\n" not in str(e.value)
    validate_train_config(compose_cfg("algo.imitation_target=values", "algo.imitation_temperature=0"))
