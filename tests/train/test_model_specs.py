"""The actor-critic sized from an env's specs (``make_actor_critic(cfg, observation_spec=, action_spec=)``)."""

import pytest
import torch
from torch import nn
from torchrl.data import Bounded, Categorical, Composite, OneHot, Unbounded

from pomrl.a3c.worker import check_same_shapes
from pomrl.envs import make_env
from pomrl.models import make_actor_critic

CFG = {"compute_dtype": "float32", "safety_net": True}


def sizes(model) -> tuple[int, int, int, int]:
    """(trunk input planes, policy logits, safety-net outputs, the actor spec's n) of a model."""
    conv = next(m for m in model.module[0].modules() if isinstance(m, nn.Conv2d))
    logits = model.get_policy_head().module[0].module
    safety = [m for m in model.safety_net.modules() if isinstance(m, nn.Linear)][-1]
    return conv.in_channels, logits.out_features, safety.out_features, model.get_policy_head().spec["action"].space.n


def obs_spec(planes: int, board: int = 8, batch: int = 2) -> Composite:
    return Composite(
        observation=Bounded(0.0, 1.0, shape=(batch, planes, board, board), dtype=torch.float32), shape=(batch,)
    )


def test_a_model_built_from_the_envs_specs_has_its_sizes_and_the_default_shapes():
    env = make_env({}, opponent="static", num_envs=2, seed=0)
    model = make_actor_critic(CFG, observation_spec=env.observation_spec, action_spec=env.action_spec)
    assert sizes(model) == (28, 6, 6, 6)
    default = make_actor_critic(CFG)  # no env (checkpoint loading, distill): the config's sizes, the same network
    assert {k: v.shape for k, v in model.state_dict().items()} == {k: v.shape for k, v in default.state_dict().items()}
    td = model.get_policy_operator()(env.reset())
    assert td["logits"].shape == (2, 6) and env.action_spec.is_in(td["action"])


def test_the_specs_size_the_planes_and_actions():
    model = make_actor_critic(
        {**CFG, "danger_planes": 3}, observation_spec=obs_spec(31)["observation"], action_spec=OneHot(5)
    )
    assert sizes(model) == (31, 5, 5, 5)
    out = model.get_policy_operator()(Composite(observation=obs_spec(31)["observation"], shape=(2,)).rand())
    assert out["logits"].shape == (2, 5)
    assert model.safety_net(out)["safety_logits"].shape == (2, 5)
    shared = make_actor_critic({**CFG, "danger_planes": 3})  # the parent's model, sized from the config: 6 actions
    with pytest.raises(ValueError, match=r"the worker's env specs size the model's .* as \[5, 128\]"):
        check_same_shapes(model, shared)


@pytest.mark.parametrize(
    ("cfg", "obs", "action", "match"),
    [
        ({"danger_planes": 2}, obs_spec(28), Categorical(6), r"has 28 planes but the model config reads 30 .*=2\)"),
        ({}, obs_spec(30), Categorical(6), r"has 30 planes but the model config reads 28"),
        ({}, obs_spec(28, board=9), Categorical(6), r"board is \[9, 9\]"),
        ({}, Unbounded(shape=(2, 28 * 64)), Categorical(6), r"must be \[\.\.\., planes, 8, 8\]"),
        ({}, obs_spec(28), Unbounded(shape=(2,)), r"action spec must be discrete"),
    ],
)
def test_a_spec_that_disagrees_with_the_config_is_refused(cfg, obs, action, match):
    with pytest.raises(ValueError, match=match):
        make_actor_critic(cfg, observation_spec=obs, action_spec=action)
