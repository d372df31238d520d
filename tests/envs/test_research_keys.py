"""The env's optional keys for the research options: ``safe_mask`` (model.action_filter) and ``opponent_action``
(the learned opponent model)."""

from __future__ import annotations

import numpy as np
import torch
from torchrl.envs import check_env_specs

from pomrl.agents import MEMORY_SIZE
from pomrl.agents.safe_random import safe_action_mask
from pomrl.envs import MiniPommermanEnv, make_env
from pomrl.sim import step


def _play(env, T, seed=0):
    g = torch.Generator().manual_seed(seed)
    td = env.reset()
    out = []
    for _ in range(T):
        td.set("action", torch.randint(0, 6, env.batch_size, generator=g))
        data, td = env.step_and_maybe_reset(td)
        out.append(data.clone())
    return torch.stack(out, 0)


def test_specs_and_default_keys():
    env = MiniPommermanEnv(num_envs=3, opponent="random", seed=1, safe_mask=True, opponent_action=True)
    check_env_specs(env)
    keys = set(env.reset().keys())
    assert {"safe_mask", "opponent_action"} <= keys
    plain = set(MiniPommermanEnv(num_envs=3, seed=1).reset().keys())
    assert keys - plain == {"safe_mask", "opponent_action"}  # off by default
    assert make_env({"num_envs": 2, "safe_mask": True}).reset()["safe_mask"].shape == (2, 6)


def test_safe_mask_is_the_compiled_function_of_the_state():
    env = MiniPommermanEnv(num_envs=8, opponent="random", seed=3, safe_mask=True)
    data = _play(env, 60)
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    want = np.zeros(6, dtype=np.bool_)
    n_restricted = 0
    for td in (data, data["next"]):
        states, seats, masks = td["state"].numpy(), td["seat"].numpy(), td["safe_mask"].numpy()
        for s, q, m in zip(states.reshape(-1, states.shape[-1]), seats.reshape(-1), masks.reshape(-1, 6)):
            safe_action_mask(s, q, mem, want)
            assert np.array_equal(m, want) and m.any()
            n_restricted += not m.all()
    assert n_restricted > 20  # random play puts the learner near bombs: the mask is not trivially all-true


def test_opponent_action_is_the_move_the_opponent_made():
    """Replaying each recorded step (learner action + opponent_action) from the root state gives the next state; the
    option does not change the games."""
    env = MiniPommermanEnv(num_envs=6, opponent="simple", seed=5, opponent_action=True)
    data = _play(env, 80)
    same = _play(MiniPommermanEnv(num_envs=6, opponent="simple", seed=5), 80)
    assert torch.equal(data["next", "state"], same["next", "state"])
    opp = data["next", "opponent_action"]
    assert opp.dtype == torch.int64 and len(torch.unique(opp)) >= 4
    for t in range(80):
        for b in range(6):
            s = data["state"][t, b].numpy().copy()
            a, o, seat = int(data["action"][t, b]), int(opp[t, b]), int(data["seat"][t, b])
            step(s, *((a, o) if seat == 0 else (o, a)))
            assert np.array_equal(s, data["next", "state"][t, b].numpy()), (t, b)
