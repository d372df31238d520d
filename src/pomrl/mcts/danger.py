"""Where the planner matters: ``is_danger(state, seat)``, compiled, on the danger timeline of safe_random.

A state is **dangerous** for the player ``seat`` (alive) when either

1. **a bomb or a flame can reach it:** some cell of its neighbourhood (its own cell and its up-to-4 neighbours
   on the board) is deadly at some step of the danger timeline
   (:func:`pomrl.agents.safe_random.danger_timeline`: every bomb's blast, rays traced on the current board, at
   the step it explodes, chain reactions included, and the three steps its flames burn; standing flames for their
   remaining life). So: any bomb on the board whose blast would cover the player's cell or a neighbouring cell
   when it explodes (every bomb explodes within its life, at most 10 steps), or flames on or next to it; or
2. **the opponent is within reach:** the opponent is alive and its Manhattan distance to the player is at most
   the opponent's blast strength + 2 (a bomb laid there covers ``blast - 1`` cells each way, and either player
   can close 1-2 cells before it matters).

Otherwise the state is **quiet**. A dead player is never in danger (it has no move). The test costs at most one
danger timeline (safe_random's decision without the reachability; rule 2 is checked first): 0.6-0.8 µs per state
measured on mid-game positions of a loaded machine (``is_danger_us`` of ``python -m pomrl.bench --only mcts``).

Used by the demonstrator's ``trigger: danger`` (the planner acts only on dangerous states) and ``budget:
adaptive`` (dangerous states get more rollouts); see ``docs/mcts.md``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..agents.safe_random import T_MAX, danger_timeline, expand_bits
from ..sim.constants import A_ALIVE, A_BLAST, A_COL, A_ROW, AGENT_FIELDS, NCELLS, OFF_AGENTS, N

_ONE = np.uint64(1)
_ZERO = np.uint64(0)
REACH_MARGIN = 2  # rule 2: Manhattan distance <= the opponent's blast strength + REACH_MARGIN


@njit(cache=True)
def is_danger_ws(s, seat, scratch, masks):
    """:func:`is_danger` with caller-provided scratch: ``scratch`` int16 [3, NCELLS], ``masks`` uint64 [2, T_MAX]."""
    ao = OFF_AGENTS + seat * AGENT_FIELDS
    if s[ao + A_ALIVE] == 0:
        return False
    eo = OFF_AGENTS + (1 - seat) * AGENT_FIELDS
    if s[eo + A_ALIVE] != 0:
        dist = abs(s[ao + A_ROW] - s[eo + A_ROW]) + abs(s[ao + A_COL] - s[eo + A_COL])
        if dist <= s[eo + A_BLAST] + REACH_MARGIN:
            return True
    deadly = masks[0]
    last = danger_timeline(s=s, cells=scratch[0], blasts=scratch[1], expl=scratch[2], deadly=deadly, blocked=masks[1])
    me = _ONE << np.uint64(s[ao + A_ROW] * N + s[ao + A_COL])
    near = me | expand_bits(me)
    for k in range(1, last + 1):
        if deadly[k] & near != _ZERO:
            return True
    return False


@njit(cache=True)
def is_danger(s, seat):
    """Whether state ``s`` is dangerous for player ``seat`` (0/1); the rule is in the module docstring."""
    scratch = np.empty((3, NCELLS), dtype=np.int16)
    masks = np.empty((2, T_MAX), dtype=np.uint64)
    return is_danger_ws(s, seat, scratch, masks)


@njit(cache=True)
def is_danger_batch(states, seats, out):
    """:func:`is_danger` for every game of ``states [B, S]`` into ``out`` (bool [B])."""
    scratch = np.empty((3, NCELLS), dtype=np.int16)
    masks = np.empty((2, T_MAX), dtype=np.uint64)
    for b in range(states.shape[0]):
        out[b] = is_danger_ws(states[b], seats[b], scratch, masks)
