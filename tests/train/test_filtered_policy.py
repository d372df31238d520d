"""A policy trained with the safe-action filter (model.action_filter=safe) is evaluated with its filter, and
without it on request (evaluate's action_filter=none)."""

from __future__ import annotations

import numpy as np
import torch

from pomrl.agents.memory import MEMORY_SIZE
from pomrl.agents.safe_random import safe_action_mask_batch
from pomrl.checkpoint import load_policy, policy_from_weights, save_checkpoint
from pomrl.models import make_actor_critic


def _states(n: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """States of random games vs Static (with bombs and flames around), from the env."""
    from pomrl.envs import MiniPommermanEnv

    env = MiniPommermanEnv(num_envs=n, opponent="static", seed=3)
    td = env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(12):
        td.set("action", torch.randint(0, 6, (n,), generator=gen))
        _, td = env.step_and_maybe_reset(td)
    return td["state"].numpy(), td["seat"].numpy()


def test_a_filtered_policy_puts_no_mass_on_unsafe_actions_and_the_override_removes_the_filter(tmp_path):
    torch.manual_seed(0)
    cfg = {"action_filter": "safe", "compute_dtype": "float32"}
    model = make_actor_critic(cfg)
    states, seats = _states()
    safe = np.zeros((len(states), 6), dtype=np.bool_)
    safe_action_mask_batch(states, seats, np.zeros(MEMORY_SIZE, dtype=np.int16), safe)
    assert (~safe).any()  # the sample has unsafe actions to mask
    filtered = policy_from_weights(model.state_dict(), cfg).probs(states, seats)
    assert torch.all(filtered[torch.from_numpy(~safe)] == 0)
    save_checkpoint(
        tmp_path / "last.pt",
        {"model": model.state_dict(), "optimizer": {}, "counters": {}, "config": {"model": cfg}},
    )
    unfiltered = load_policy(tmp_path, action_filter="none").probs(states, seats)
    assert torch.all(unfiltered[torch.from_numpy(~safe)] > 0)
    torch.testing.assert_close(load_policy(tmp_path).probs(states, seats), filtered)
