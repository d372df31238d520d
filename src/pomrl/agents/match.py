"""Compiled game loop between two built-in agents: ``play_games(kind0, kind1, n, seed, start_mode, tie_mode)``.

Seats alternate: the first-named agent (``kind0``) plays agent 0 in even games and agent 1 in odd games, as in
the reference's outcome measurements (rules.md §11). Each game ``g`` draws its board from its own stream and each
seat its own agent stream, all derived from ``seed`` (``make_rngs(seed, 3 * n)``), and both agents start with a
fresh memory, so the same arguments always give the same games.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pomrl.sim.constants import (
    A_ALIVE,
    AGENT_FIELDS,
    OFF_AGENTS,
    OFF_STEP,
    STATE_SIZE,
    start_mode_id,
    tie_mode_id,
)
from pomrl.sim.core import WORKSPACE_SIZE, is_done, reward, step_ws
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rngs

from .memory import MEMORY_SIZE
from .policy import act, opponent_id, reset_memory

# outcome codes for the first-named agent
WIN, LOSS, TIE = 1, -1, 0


@njit(cache=True)
def play_one(s, kind_a0, kind_a1, board_rng, rng0, rng1, mem0, mem1, ws, start_mode):
    """Play one game to the end from a fresh board; ``s`` holds the final state. Returns the number of steps."""
    reset(s, board_rng, start_mode)
    reset_memory(mem0)
    reset_memory(mem1)
    while not is_done(s):
        a0 = act(kind_a0, s, 0, mem0, rng0) if s[OFF_AGENTS + A_ALIVE] != 0 else 0
        a1 = act(kind_a1, s, 1, mem1, rng1) if s[OFF_AGENTS + AGENT_FIELDS + A_ALIVE] != 0 else 0
        step_ws(s, a0, a1, ws)
    return s[OFF_STEP]


@njit(cache=True)
def _play_games(kind0, kind1, n, rngs, start_mode, tie_mode, outcome, timeout, length, rew):
    s = np.zeros(STATE_SIZE, dtype=np.int16)
    ws = np.zeros(WORKSPACE_SIZE, dtype=np.int32)
    mem0 = np.zeros(MEMORY_SIZE, dtype=np.int16)
    mem1 = np.zeros(MEMORY_SIZE, dtype=np.int16)
    total = 0
    for g in range(n):
        first = g % 2  # the seat of the first-named agent
        ka0 = kind0 if first == 0 else kind1
        ka1 = kind1 if first == 0 else kind0
        steps = play_one(s, ka0, ka1, rngs[3 * g], rngs[3 * g + 1], rngs[3 * g + 2], mem0, mem1, ws, start_mode)
        total += steps
        length[g] = steps
        alive_first = s[OFF_AGENTS + first * AGENT_FIELDS + A_ALIVE] != 0
        alive_second = s[OFF_AGENTS + (1 - first) * AGENT_FIELDS + A_ALIVE] != 0
        if alive_first and not alive_second:
            outcome[g] = WIN
        elif alive_second and not alive_first:
            outcome[g] = LOSS
        else:
            outcome[g] = TIE
        timeout[g] = alive_first and alive_second
        rew[g] = reward(s, first, tie_mode)
    return total


def _kind(k: int | str) -> int:
    if isinstance(k, str):
        return opponent_id(k)
    if int(k) not in (0, 1, 2, 3):
        raise ValueError(f"unknown agent kind {k!r}; expected 0..3 or a name")
    return int(k)


def play_games(
    kind0: int | str,
    kind1: int | str,
    n: int,
    seed: int,
    start_mode: int | str = "reference",
    tie_mode: int | str = "reference",
) -> dict[str, np.ndarray]:
    """Play ``n`` games of ``kind0`` (the first-named agent) against ``kind1``, seats alternated.

    Kinds are ids or names of :data:`pomrl.agents.OPPONENTS`; modes are ids or names of
    ``pomrl.sim.constants.START_MODES`` / ``TIE_MODES``. Returns numpy arrays of length ``n``, all from the
    first-named agent's side: ``outcome`` (int8: 1 win, -1 loss, 0 tie), ``timeout`` (bool: a tie by reaching
    step 800 with both alive; other ties are double deaths), ``length`` (steps), ``reward`` (float32, its
    final reward under ``tie_mode``) and ``seat`` (its agent id, ``g % 2``).
    """
    if int(n) < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    sm = start_mode_id(start_mode) if isinstance(start_mode, str) else int(start_mode)
    tm = tie_mode_id(tie_mode) if isinstance(tie_mode, str) else int(tie_mode)
    if sm not in (0, 1):
        raise ValueError(f"unknown start mode {start_mode!r}")
    if tm not in (0, 1):
        raise ValueError(f"unknown tie mode {tie_mode!r}")
    n = int(n)
    rngs = make_rngs(seed, 3 * max(n, 1))
    outcome = np.zeros(n, dtype=np.int8)
    timeout = np.zeros(n, dtype=np.bool_)
    length = np.zeros(n, dtype=np.int64)
    rew = np.zeros(n, dtype=np.float32)
    _play_games(_kind(kind0), _kind(kind1), n, rngs, sm, tm, outcome, timeout, length, rew)
    return {
        "outcome": outcome,
        "timeout": timeout,
        "length": length,
        "reward": rew,
        "seat": (np.arange(n) % 2).astype(np.int64),
    }


def summarize(res: dict[str, np.ndarray]) -> dict[str, float]:
    """Counts in the reference's categories (win, loss, tie_double_death, tie_timeout), mean reward and length."""
    o = res["outcome"]
    return {
        "games": int(o.shape[0]),
        "win": int((o == WIN).sum()),
        "loss": int((o == LOSS).sum()),
        "tie_double_death": int(((o == TIE) & ~res["timeout"]).sum()),
        "tie_timeout": int(((o == TIE) & res["timeout"]).sum()),
        "mean_reward": float(res["reward"].mean()) if o.shape[0] else 0.0,
        "mean_len": float(res["length"].mean()) if o.shape[0] else 0.0,
    }
