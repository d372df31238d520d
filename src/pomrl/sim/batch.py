"""Batched helpers: many games in one ``[B, STATE_SIZE]`` array, stepped or reset in one compiled call."""

from __future__ import annotations

import numpy as np
from numba import njit

from .constants import NUM_AGENTS
from .core import is_done, reward, step_ws
from .generate import reset


@njit(cache=True)
def step_batch(states, actions, tie_mode, ws, rewards_out, done_out):
    """Step every game ``b`` with ``actions[b, 0]`` (agent 0) and ``actions[b, 1]`` (agent 1).

    Args: states [B, S] int16 (in place), actions [B, 2] int, tie_mode int, ws a workspace,
    rewards_out [B, 2] float32 (written), done_out [B] bool (written). Games already done are stepped anyway;
    callers reset them first.
    """
    for b in range(states.shape[0]):
        s = states[b]
        step_ws(s, actions[b, 0], actions[b, 1], ws)
        for p in range(NUM_AGENTS):
            rewards_out[b, p] = reward(s, p, tie_mode)
        done_out[b] = is_done(s)


@njit(cache=True)
def reset_batch(states, rngs, mask, start_mode):
    """Regenerate the games ``b`` with ``mask[b]`` true, each from its own stream ``rngs[b]`` ([B, 1] uint64)."""
    for b in range(states.shape[0]):
        if mask[b]:
            reset(states[b], rngs[b], start_mode)


def new_batch(n: int) -> np.ndarray:
    """An all-zero [n, STATE_SIZE] batch of states."""
    from .constants import STATE_SIZE

    return np.zeros((n, STATE_SIZE), dtype=np.int16)
