"""safe_random: a uniform random player that refuses moves the known bombs and flames make fatal.

The rule (``safe_random_act``), on the current state, from the agent's own point of view:

1. **Danger timeline.** Each bomb explodes ``life`` steps from now (a bomb showing life 1 explodes in the next
   step), or earlier if the blast of a bomb that explodes earlier covers its cell (chain reactions, iterated to a
   fixed point). A blast covers the bomb's cell and ``blast_strength - 1`` cells in each direction, stopping
   before rigid walls and at (including) the first wood, as in rules.md §6.9; rays are traced on the current
   board, so wood destroyed by an earlier explosion still stops later rays (an approximation). A blast at step
   ``e`` makes its cells deadly after steps ``e``, ``e + 1`` and ``e + 2`` (the flames' three states); an
   existing flame of life ``L`` is deadly after steps ``1..L``. Moving bombs are treated as standing still and
   the enemy is assumed to lay no new bomb.
2. **Movement model.** A move goes to the neighbouring cell unless it is off the board, rigid, wood (until the
   step after a blast destroys it), a bomb (until it explodes) or the enemy's current cell; then the agent
   stays. Kicks are not modelled: when the agent can kick, a move into a bomb is never counted safe (it is
   only drawn in the last resort of step 4). Stop and Bomb stay. Bomb adds a bomb of the agent's blast strength on its
   cell exploding 10 steps from now (or earlier by a chain) when the agent has ammo and no bomb lies there.
3. **Safe action.** After the action's first step the agent must stand on a non-deadly cell, and from there a
   sequence of moves/stops must exist that never stands on a deadly cell up to the last step at which any
   cell is deadly (a time-expanded reachability on 64-bit bitboards).
4. Draw uniformly among the safe actions; if there is none, among the actions whose first step is not deadly;
   if none either, among all 6. One ``choice`` per decision from ``src``.

The candidate set of rule 4 is one compiled function, :func:`safe_action_bits` (a 6-bit mask; never empty), also
written as a bool[6] mask by :func:`safe_action_mask` (the env's ``safe_mask`` key, the policy's ``action_filter:
safe``, the UCT root filter). :func:`danger_timeline` (rule 1 on a state) also serves
:func:`pomrl.mcts.danger.is_danger`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pomrl.sim.constants import (
    A_ALIVE,
    A_AMMO,
    A_BLAST,
    A_COL,
    A_KICK,
    A_ROW,
    AGENT0,
    AGENT_FIELDS,
    B_BLAST,
    B_COL,
    B_LIFE,
    B_ROW,
    BOMB_FIELDS,
    BOMB_LIFE,
    NCELLS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_FLAMES,
    OFF_NBOMBS,
    RIGID,
    STOP,
    WOOD,
    N,
)
from pomrl.sim.core import COL_DELTA, ROW_DELTA

from .draws import choice
from .memory import SCR_AUX, SCR_BBS, SCR_SEEN

T_MAX = 16  # time slots 0..15; bombs explode by step 10, flames last to step 12

_ONE = np.uint64(1)
_ZERO = np.uint64(0)
_COL0 = np.uint64(0x0101010101010101)
_COL7 = np.uint64(0x8080808080808080)
_S1 = np.uint64(1)
_S8 = np.uint64(8)
_DR = ROW_DELTA
_DC = COL_DELTA


@njit(cache=True, inline="always")
def _bit(cell):
    return _ONE << np.uint64(cell)


@njit(cache=True, inline="always")
def _expand(r):
    """Cells one step (4-neighbour) from the set ``r``."""
    return (r >> _S8) | (r << _S8) | ((r >> _S1) & ~_COL7) | ((r << _S1) & ~_COL0)


expand_bits = _expand  # public name (pomrl.mcts.danger)


@njit(cache=True)
def blast_cover(board, cell, blast):
    """Bitboard of the cells a bomb at ``cell`` with ``blast`` strength covers on ``board`` (rules.md §6.9)."""
    cov = _bit(cell)
    r0 = cell // N
    c0 = cell % N
    for d in range(1, 5):
        for k in range(1, blast):
            r = r0 + k * _DR[d]
            c = c0 + k * _DC[d]
            if r < 0 or r >= N or c < 0 or c >= N:
                break
            q = r * N + c
            if board[q] == RIGID:
                break
            cov |= _bit(q)
            if board[q] == WOOD:
                break
    return cov


@njit(cache=True)
def _timeline(board, cells, blasts, expl, nb, deadly, blocked, flames):
    """Fill ``deadly[k]`` / ``blocked[k]`` (bitboards, arrival after step k) from the bombs and flames."""
    # chain reactions: a bomb covered by an earlier blast explodes with it
    changed = True
    while changed:
        changed = False
        for i in range(nb):
            cov = blast_cover(board, cells[i], blasts[i])
            for j in range(nb):
                if expl[j] > expl[i] and (cov >> np.uint64(cells[j])) & _ONE:
                    expl[j] = expl[i]
                    changed = True
    static = _ZERO
    wood = _ZERO
    for q in range(NCELLS):
        if board[q] == RIGID:
            static |= _bit(q)
        elif board[q] == WOOD:
            wood |= _bit(q)
    for k in range(T_MAX):
        deadly[k] = _ZERO
        blocked[k] = static | wood
    for q in range(NCELLS):
        for life in range(1, 3):
            if flames[3 * q + life] > 0:
                for k in range(1, life + 1):
                    deadly[k] |= _bit(q)
    for i in range(nb):
        e = expl[i]
        cov = blast_cover(board, cells[i], blasts[i])
        for k in range(e, min(e + 3, T_MAX)):
            deadly[k] |= cov
        for k in range(e + 1, T_MAX):
            blocked[k] &= ~(cov & wood)  # destroyed wood no longer blocks
    for i in range(nb):
        for k in range(1, min(expl[i] + 1, T_MAX)):
            blocked[k] |= _bit(cells[i])  # a bomb blocks moves until it explodes
    last = 0
    for k in range(1, T_MAX):
        if deadly[k] != _ZERO:
            last = k
    return last


@njit(cache=True)
def _survives(start, deadly, blocked, last, enemy_bit):
    """Can an agent at ``start`` after step 1 avoid every deadly cell up to step ``last``?"""
    r = _bit(start) & ~deadly[1]
    for k in range(2, last + 1):
        if r == _ZERO:
            return False
        r = (r | (_expand(r) & ~blocked[k] & ~enemy_bit)) & ~deadly[k]
    return r != _ZERO


@njit(cache=True)
def load_bombs(s, cells, blasts, expl):
    """Copy the bomb list of ``s`` into ``cells`` (row * 8 + col), ``blasts`` and ``expl`` (steps until it explodes,
    its life); returns the number of bombs."""
    nb = s[OFF_NBOMBS]
    for k in range(nb):
        bo = OFF_BOMBS + k * BOMB_FIELDS
        cells[k] = s[bo + B_ROW] * N + s[bo + B_COL]
        blasts[k] = s[bo + B_BLAST]
        expl[k] = s[bo + B_LIFE]
    return nb


@njit(cache=True)
def danger_timeline(s, cells, blasts, expl, deadly, blocked):
    """The danger timeline of the bombs and flames of ``s`` (rule 1 of the module docstring): fills ``deadly[k]`` /
    ``blocked[k]`` (uint64 bitboards [T_MAX], arrival after step k) using ``cells`` / ``blasts`` / ``expl`` (int
    arrays of >= NCELLS slots) as scratch; returns the last step at which some cell is deadly (0 if none)."""
    nb = load_bombs(s, cells, blasts, expl)
    board = s[OFF_BOARD : OFF_BOARD + NCELLS]
    flames = s[OFF_FLAMES : OFF_FLAMES + 3 * NCELLS]
    return _timeline(
        board=board, cells=cells, blasts=blasts, expl=expl, nb=nb, deadly=deadly, blocked=blocked, flames=flames
    )


@njit(cache=True)
def safe_action_bits(s, seat, mem):
    """The actions safe_random draws from, as a 6-bit mask (bit ``a`` = action ``a``): the safe actions of rule 3,
    else those whose first step is not deadly, else all 6 (rule 4; never 0). A dead agent gets Stop only.

    Uses the scratch part of ``mem`` (:mod:`pomrl.agents.memory`).
    """
    ao = OFF_AGENTS + seat * AGENT_FIELDS
    if s[ao + A_ALIVE] == 0:
        return 1
    board = s[OFF_BOARD : OFF_BOARD + NCELLS]
    flames = s[OFF_FLAMES : OFF_FLAMES + 3 * NCELLS]
    me = s[ao + A_ROW] * N + s[ao + A_COL]
    eo = OFF_AGENTS + (1 - seat) * AGENT_FIELDS
    enemy_bit = _ZERO
    if s[eo + A_ALIVE] != 0 and board[s[eo + A_ROW] * N + s[eo + A_COL]] == AGENT0 + 1 - seat:
        enemy_bit = _bit(s[eo + A_ROW] * N + s[eo + A_COL])
    # bomb list (+ one slot for the bomb this agent may lay), in the scratch plane
    cells = mem[SCR_BBS : SCR_BBS + NCELLS]
    blasts = mem[SCR_SEEN : SCR_SEEN + NCELLS]
    expl = mem[SCR_AUX : SCR_AUX + NCELLS]
    masks = np.empty((2, T_MAX), dtype=np.uint64)  # the one allocation: 2 x 16 bitboards
    deadly = masks[0]
    blocked = masks[1]
    last = danger_timeline(s=s, cells=cells, blasts=blasts, expl=expl, deadly=deadly, blocked=blocked)
    nb = s[OFF_NBOMBS]
    bomb_here = False
    bomb_cells = _ZERO
    for k in range(nb):
        bomb_cells |= _bit(cells[k])
        if cells[k] == me:
            bomb_here = True
    kicker = s[ao + A_KICK] != 0
    safe = 0
    ok1 = 0
    for a in range(6):  # Bomb last: its timeline overwrites the shared one
        if a == 5:
            if bomb_here or s[ao + A_AMMO] <= 0:
                continue  # no bomb gets laid: same outcome as Stop, judged with it below
            cells[nb] = me
            blasts[nb] = s[ao + A_BLAST]
            for k in range(nb):
                expl[k] = s[OFF_BOMBS + k * BOMB_FIELDS + B_LIFE]
            expl[nb] = BOMB_LIFE
            b_last = _timeline(
                board=board,
                cells=cells,
                blasts=blasts,
                expl=expl,
                nb=nb + 1,
                deadly=deadly,
                blocked=blocked,
                flames=flames,
            )
            ok_first = (deadly[1] & _bit(me)) == _ZERO
            ok_all = _survives(start=me, deadly=deadly, blocked=blocked, last=b_last, enemy_bit=enemy_bit)
        else:
            t = me
            if a != 0:
                r = me // N + _DR[a]
                c = me % N + _DC[a]
                if 0 <= r < N and 0 <= c < N:
                    q = r * N + c
                    if kicker and (bomb_cells >> np.uint64(q)) & _ONE:
                        continue  # a kick: not modelled, so never counted safe (only the last resort)
                    if not ((blocked[1] | enemy_bit) >> np.uint64(q)) & _ONE:
                        t = q
            ok_first = (deadly[1] & _bit(t)) == _ZERO
            ok_all = _survives(start=t, deadly=deadly, blocked=blocked, last=last, enemy_bit=enemy_bit)
        if ok_all:
            safe |= 1 << a
        if ok_first:
            ok1 |= 1 << a
    # a Bomb that lays nothing behaves like Stop
    if bomb_here or s[ao + A_AMMO] <= 0:
        safe |= (safe & 1) << 5
        ok1 |= (ok1 & 1) << 5
    if safe != 0:
        return safe
    if ok1 != 0:
        return ok1
    return 63


@njit(cache=True)
def safe_action_mask(s, seat, mem, out6):
    """Write into ``out6`` (bool[6]) the actions safe_random draws from (:func:`safe_action_bits`): the actions the
    known bombs and flames do not make fatal, with safe_random's fallbacks, so at least one is true."""
    bits = safe_action_bits(s, seat, mem)
    for a in range(6):
        out6[a] = (bits >> a) & 1 != 0


@njit(cache=True)
def safe_action_mask_batch(states, seats, mem, out):
    """:func:`safe_action_mask` for every game of ``states [B, S]`` into ``out`` (bool [B, 6]); ``mem`` is one
    scratch memory row (``int16[MEMORY_SIZE]``)."""
    for b in range(states.shape[0]):
        safe_action_mask(states[b], seats[b], mem, out[b])


@njit(cache=True)
def safe_random_act(s, seat, mem, src):
    """The safe_random action (0..5) of agent ``seat`` in state ``s`` (rule in the module docstring): one
    ``choice`` among the actions of :func:`safe_action_bits`, in increasing order.

    Uses the scratch part of ``mem``; ``src`` is a :mod:`pomrl.agents.draws` source. A dead agent returns Stop.
    """
    if s[OFF_AGENTS + seat * AGENT_FIELDS + A_ALIVE] == 0:
        return STOP
    bits = safe_action_bits(s, seat, mem)
    n = 0
    for a in range(6):
        n += (bits >> a) & 1
    k = choice(src, n)
    for a in range(6):
        if (bits >> a) & 1:
            if k == 0:
                return a
            k -= 1
    return STOP
