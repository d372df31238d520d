"""The step function of the reference game (rules.md §5-§6), compiled with numba, on the flat state of
:mod:`pomrl.sim.constants`.

The code follows rules.md §6 literally, section by section (6.1 ... 6.10); the comments name the section.
Positions are cell indices ``row * 8 + col``. All functions work in place on one state vector; batched helpers
live in :mod:`pomrl.sim.batch`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .constants import (
    A_ALIVE,
    A_AMMO,
    A_BLAST,
    A_COL,
    A_KICK,
    A_ROW,
    AGENT0,
    AGENT_FIELDS,
    AMMO_CAP,
    B_BLAST,
    B_COL,
    B_DIR,
    B_LIFE,
    B_OWNER,
    B_ROW,
    BLAST_CAP,
    BOMB,
    BOMB_FIELDS,
    BOMB_LIFE,
    EXTRA_BOMB,
    FLAMES,
    INCR_RANGE,
    KICK,
    MAX_BOMBS,
    MAX_STEPS,
    NCELLS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_FLAMES,
    OFF_ITEMS,
    OFF_NBOMBS,
    OFF_NFLAMES,
    OFF_STEP,
    PASSAGE,
    RESULT_INCOMPLETE,
    RESULT_TIE,
    RESULT_WIN,
    RIGID,
    STATE_SIZE,
    TIE_PAPER,
    WOOD,
    N,
)

# row/col deltas by action / direction code (0 Stop, 1 Up, 2 Down, 3 Left, 4 Right)
_DR = np.array([0, -1, 1, 0, 0, 0], dtype=np.int64)
_DC = np.array([0, 0, 0, -1, 1, 0], dtype=np.int64)

# public names for other rooms' compiled code (agents, features): one definition of the board geometry
ROW_DELTA = _DR
COL_DELTA = _DC

# workspace layout (int32), so the hot step allocates nothing
_W_OCCA = 0
_W_OCCB = _W_OCCA + NCELLS
_W_BLAST = _W_OCCB + NCELLS
_W_BDES = _W_BLAST + NCELLS
_W_BPOS = _W_BDES + MAX_BOMBS
_W_KICKEDBY = _W_BPOS + MAX_BOMBS
_W_CROSS_E = _W_KICKEDBY + MAX_BOMBS
_W_CROSS_I = _W_CROSS_E + MAX_BOMBS + 2
_W_CROSS_A = _W_CROSS_I + MAX_BOMBS + 2
_W_DELB_K = _W_CROSS_A + MAX_BOMBS + 2
_W_DELB_P = _W_DELB_K + MAX_BOMBS
WORKSPACE_SIZE = _W_DELB_P + MAX_BOMBS


def new_state() -> np.ndarray:
    """An all-zero state vector (an empty board with no agents alive); fill it with a generator or loader."""
    return np.zeros(STATE_SIZE, dtype=np.int16)


def new_workspace() -> np.ndarray:
    """Scratch memory for :func:`step_ws`; one per thread of play."""
    return np.zeros(WORKSPACE_SIZE, dtype=np.int32)


@njit(cache=True, inline="always")
def _is_powerup(v):
    return v == EXTRA_BOMB or v == INCR_RANGE or v == KICK


@njit(cache=True, inline="always")
def _target(cell, d):
    """Cell reached from ``cell`` in direction ``d`` (1..4), or -1 off the board."""
    r = cell // N + _DR[d]
    c = cell % N + _DC[d]
    if r < 0 or r >= N or c < 0 or c >= N:
        return -1
    return r * N + c


@njit(cache=True, inline="always")
def _burning(s, cell):
    """Whether ``cell`` holds a flame of any remaining life."""
    return s[OFF_FLAMES + 3 * cell] + s[OFF_FLAMES + 3 * cell + 1] + s[OFF_FLAMES + 3 * cell + 2] > 0


neighbour = _target  # public name: the cell one step from ``cell`` in direction ``d``, or -1 off the board


@njit(cache=True)
def _check_bomb_capacity(s, a0, a1):
    """Raise before anything changes if this step would lay more bombs than the list holds."""
    nb = s[OFF_NBOMBS]
    for aid in range(2):
        ao = OFF_AGENTS + aid * AGENT_FIELDS
        if (a0 if aid == 0 else a1) != 5 or s[ao + A_ALIVE] == 0 or s[ao + A_AMMO] <= 0:
            continue
        p = s[ao + A_ROW] * N + s[ao + A_COL]
        free = True
        for k in range(nb):
            if s[OFF_BOMBS + k * BOMB_FIELDS + B_ROW] * N + s[OFF_BOMBS + k * BOMB_FIELDS + B_COL] == p:
                free = False
        if free:
            nb += 1
    if nb > MAX_BOMBS:
        raise OverflowError("bomb list full (MAX_BOMBS): the state is left unchanged")


@njit(cache=True)
def step_ws(s, a0, a1, ws):
    """Advance state ``s`` by one step with actions ``a0`` (agent 0) and ``a1`` (agent 1), in place.

    ``ws`` is a workspace from :func:`new_workspace`. Raises ``OverflowError`` if a bomb would be laid
    into a full bomb list (cannot happen in real play, see constants).
    """
    if s[OFF_NBOMBS] >= MAX_BOMBS - 1:
        _check_bomb_capacity(s, a0, a1)

    # ---- 6.1 flames burn down (per cell; exact, see constants) ----
    if s[OFF_NFLAMES] > 0:
        total = 0
        for c in range(NCELLS):
            b3 = 3 * c
            n0 = s[OFF_FLAMES + b3]
            n1 = s[OFF_FLAMES + b3 + 1]
            n2 = s[OFF_FLAMES + b3 + 2]
            if n0 + n1 + n2 == 0:
                continue
            if n0 > 0:
                # the first dying flame pops the hidden item onto the board, any further one leaves Passage
                if n0 == 1 and s[OFF_ITEMS + c] != 0:
                    s[OFF_BOARD + c] = s[OFF_ITEMS + c]
                else:
                    s[OFF_BOARD + c] = PASSAGE
                s[OFF_ITEMS + c] = 0
            s[OFF_FLAMES + b3] = n1
            s[OFF_FLAMES + b3 + 1] = n2
            s[OFF_FLAMES + b3 + 2] = 0
            if n1 + n2 > 0:
                s[OFF_BOARD + c] = FLAMES
                total += n1 + n2
        s[OFF_NFLAMES] = total

    # ---- 6.2 agents: clear their cells, lay bombs, choose intended cells ----
    alive_id0 = -1
    alive_id1 = -1
    na = 0
    for aid in range(2):
        if s[OFF_AGENTS + aid * AGENT_FIELDS + A_ALIVE] != 0:
            if na == 0:
                alive_id0 = aid
            else:
                alive_id1 = aid
            na += 1
    pos0 = -1
    pos1 = -1
    des0 = -1
    des1 = -1
    nb = s[OFF_NBOMBS]
    # Every cell still burning after 6.1 shows FLAMES. Only an agent's or a bomb's cell cleared below can hide
    # one again (never in reachable play, rules.md §2; the fuzz traces have such states), and only then does 6.10
    # redraw the flames of the whole board; otherwise it draws the new blast cells alone.
    redraw = False
    for i in range(na):
        aid = alive_id0 if i == 0 else alive_id1
        ao = OFF_AGENTS + aid * AGENT_FIELDS
        p = s[ao + A_ROW] * N + s[ao + A_COL]
        if s[OFF_NFLAMES] > 0 and _burning(s, p):
            redraw = True
        s[OFF_BOARD + p] = PASSAGE
        d = p
        act = a0 if aid == 0 else a1
        if act == 5:
            free = True
            for k in range(nb):
                if s[OFF_BOMBS + k * BOMB_FIELDS + B_ROW] * N + s[OFF_BOMBS + k * BOMB_FIELDS + B_COL] == p:
                    free = False
                    break
            if free and s[ao + A_AMMO] > 0:
                s[ao + A_AMMO] -= 1
                bo = nb * BOMB_FIELDS
                s[OFF_BOMBS + bo + B_ROW] = p // N
                s[OFF_BOMBS + bo + B_COL] = p % N
                s[OFF_BOMBS + bo + B_OWNER] = aid
                s[OFF_BOMBS + bo + B_LIFE] = BOMB_LIFE
                s[OFF_BOMBS + bo + B_BLAST] = s[ao + A_BLAST]
                s[OFF_BOMBS + bo + B_DIR] = 0
                nb += 1
                s[OFF_NBOMBS] = nb
        elif act >= 1 and act <= 4:
            t = _target(p, act)
            if t >= 0 and s[OFF_BOARD + t] != RIGID and s[OFF_BOARD + t] != WOOD:
                d = t
        if i == 0:
            pos0 = p
            des0 = d
        else:
            pos1 = p
            des1 = d

    # ---- 6.3 bombs: clear their cells, choose intended cells ----
    any_move = des0 != pos0 or des1 != pos1
    for k in range(nb):
        bo = k * BOMB_FIELDS
        p = s[OFF_BOMBS + bo + B_ROW] * N + s[OFF_BOMBS + bo + B_COL]
        if s[OFF_NFLAMES] > 0 and _burning(s, p):
            redraw = True
        s[OFF_BOARD + p] = PASSAGE
        ws[_W_BPOS + k] = p
        ws[_W_BDES + k] = p
        ws[_W_KICKEDBY + k] = -1
        dr = s[OFF_BOMBS + bo + B_DIR]
        if dr != 0:
            t = _target(p, dr)
            if t >= 0:
                v = s[OFF_BOARD + t]
                if not _is_powerup(v) and v != RIGID and v != WOOD:
                    ws[_W_BDES + k] = t
                    any_move = True

    kick_of0 = -1
    kick_of1 = -1
    if any_move:
        for z in range(2 * NCELLS):  # occa and occb, adjacent in the workspace
            ws[_W_OCCA + z] = 0
        # ---- 6.4 swaps (edge crossings) ----
        ncross = 0
        for i in range(na):
            p = pos0 if i == 0 else pos1
            d = des0 if i == 0 else des1
            if d != p:
                e = min(p, d) * NCELLS + max(p, d)
                found = -1
                for x in range(ncross):
                    if ws[_W_CROSS_E + x] == e:
                        found = x
                        break
                if found >= 0:
                    # agent-agent swap: both stay (the earlier one can only be agent 0)
                    des1 = pos1
                    des0 = pos0
                else:
                    ws[_W_CROSS_E + ncross] = e
                    ws[_W_CROSS_I + ncross] = i
                    ws[_W_CROSS_A + ncross] = 1
                    ncross += 1
        for k in range(nb):
            if ws[_W_BDES + k] != ws[_W_BPOS + k]:
                e = min(ws[_W_BPOS + k], ws[_W_BDES + k]) * NCELLS + max(ws[_W_BPOS + k], ws[_W_BDES + k])
                found = -1
                for x in range(ncross):
                    if ws[_W_CROSS_E + x] == e:
                        found = x
                        break
                if found >= 0:
                    ws[_W_BDES + k] = ws[_W_BPOS + k]
                    if ws[_W_CROSS_A + found] == 0:
                        j = ws[_W_CROSS_I + found]
                        ws[_W_BDES + j] = ws[_W_BPOS + j]  # bomb-bomb swap: both stay
                    # bomb-agent swap: only the bomb is sent back
                else:
                    ws[_W_CROSS_E + ncross] = e
                    ws[_W_CROSS_I + ncross] = k
                    ws[_W_CROSS_A + ncross] = 0
                    ncross += 1

        # ---- 6.5 same-target conflicts (loop A) ----
        if na > 0:
            ws[_W_OCCA + des0] += 1
        if na > 1:
            ws[_W_OCCA + des1] += 1
        for k in range(nb):
            ws[_W_OCCB + ws[_W_BDES + k]] += 1
        changed = True
        while changed:
            changed = False
            if na > 0 and des0 != pos0 and (ws[_W_OCCA + des0] > 1 or ws[_W_OCCB + des0] > 1):
                des0 = pos0
                ws[_W_OCCA + pos0] += 1
                changed = True
            if na > 1 and des1 != pos1 and (ws[_W_OCCA + des1] > 1 or ws[_W_OCCB + des1] > 1):
                des1 = pos1
                ws[_W_OCCA + pos1] += 1
                changed = True
            for k in range(nb):
                d = ws[_W_BDES + k]
                if d != ws[_W_BPOS + k] and (ws[_W_OCCB + d] > 1 or ws[_W_OCCA + d] > 1):
                    ws[_W_BDES + k] = ws[_W_BPOS + k]
                    ws[_W_OCCB + ws[_W_BPOS + k]] += 1
                    changed = True

        # ---- 6.6 agent-bomb contacts and kicks ----
        ndelb = 0
        dela0 = -1  # delayed agent reverts: positions to restore for agent index 0 / 1 (-1 = none)
        dela1 = -1
        for k in range(nb):
            d = ws[_W_BDES + k]
            if ws[_W_OCCA + d] == 0:
                continue
            i = -1
            if na > 0 and des0 == d:
                i = 0
            elif na > 1 and des1 == d:
                i = 1
            if i < 0:
                continue
            pi = pos0 if i == 0 else pos1
            if d == pi:
                if d != ws[_W_BPOS + k]:
                    ws[_W_DELB_K + ndelb] = k
                    ws[_W_DELB_P + ndelb] = ws[_W_BPOS + k]
                    ndelb += 1
                continue
            aid = alive_id0 if i == 0 else alive_id1
            ao = OFF_AGENTS + aid * AGENT_FIELDS
            if s[ao + A_KICK] == 0:
                ws[_W_DELB_K + ndelb] = k
                ws[_W_DELB_P + ndelb] = ws[_W_BPOS + k]
                ndelb += 1
                if i == 0:
                    dela0 = pi
                else:
                    dela1 = pi
                continue
            dr = a0 if aid == 0 else a1
            t = _target(d, dr)
            ok = t >= 0
            if ok:
                v = s[OFF_BOARD + t]
                ok = ws[_W_OCCA + t] == 0 and ws[_W_OCCB + t] == 0 and not _is_powerup(v) and v != RIGID and v != WOOD
            if ok:
                ws[_W_OCCB + d] = 0
                ws[_W_DELB_K + ndelb] = k
                ws[_W_DELB_P + ndelb] = t
                ndelb += 1
                ws[_W_KICKEDBY + k] = i
                if i == 0:
                    kick_of0 = k
                else:
                    kick_of1 = k
                s[OFF_BOMBS + k * BOMB_FIELDS + B_DIR] = dr
            else:
                ws[_W_DELB_K + ndelb] = k
                ws[_W_DELB_P + ndelb] = ws[_W_BPOS + k]
                ndelb += 1
                if i == 0:
                    dela0 = pi
                else:
                    dela1 = pi
        for x in range(ndelb):
            ws[_W_BDES + ws[_W_DELB_K + x]] = ws[_W_DELB_P + x]
            ws[_W_OCCB + ws[_W_DELB_P + x]] += 1
        if dela0 >= 0:
            des0 = dela0
            ws[_W_OCCA + dela0] += 1
        if dela1 >= 0:
            des1 = dela1
            ws[_W_OCCA + dela1] += 1

        # ---- 6.7 late conflicts (loop B) ----
        if ndelb > 0 or dela0 >= 0 or dela1 >= 0:
            changed = True
            while changed:
                changed = False
                for i in range(na):
                    p = pos0 if i == 0 else pos1
                    d = des0 if i == 0 else des1
                    if d != p and (ws[_W_OCCA + d] > 1 or ws[_W_OCCB + d] != 0):
                        ko = kick_of0 if i == 0 else kick_of1
                        if ko >= 0:
                            ws[_W_KICKEDBY + ko] = -1
                            ws[_W_BDES + ko] = ws[_W_BPOS + ko]
                            ws[_W_OCCB + ws[_W_BPOS + ko]] += 1
                            if i == 0:
                                kick_of0 = -1
                            else:
                                kick_of1 = -1
                        if i == 0:
                            des0 = pos0
                        else:
                            des1 = pos1
                        ws[_W_OCCA + p] += 1
                        changed = True
                for k in range(nb):
                    d = ws[_W_BDES + k]
                    if d == ws[_W_BPOS + k] and ws[_W_KICKEDBY + k] < 0:
                        continue
                    if ws[_W_OCCB + d] > 1 or ws[_W_OCCA + d] != 0:
                        ws[_W_BDES + k] = ws[_W_BPOS + k]
                        ws[_W_OCCB + ws[_W_BPOS + k]] += 1
                        changed = True
                        i = ws[_W_KICKEDBY + k]
                        if i >= 0:
                            ws[_W_KICKEDBY + k] = -1
                            if i == 0:
                                kick_of0 = -1
                                des0 = pos0
                                ws[_W_OCCA + pos0] += 1
                            else:
                                kick_of1 = -1
                                des1 = pos1
                                ws[_W_OCCA + pos1] += 1

    # ---- 6.8 apply movement, then pick-ups ----
    for k in range(nb):
        bo = k * BOMB_FIELDS
        if ws[_W_BDES + k] == ws[_W_BPOS + k] and ws[_W_KICKEDBY + k] < 0:
            s[OFF_BOMBS + bo + B_DIR] = 0
        else:
            s[OFF_BOMBS + bo + B_ROW] = ws[_W_BDES + k] // N
            s[OFF_BOMBS + bo + B_COL] = ws[_W_BDES + k] % N
    for i in range(na):
        p = pos0 if i == 0 else pos1
        d = des0 if i == 0 else des1
        if d != p:
            aid = alive_id0 if i == 0 else alive_id1
            ao = OFF_AGENTS + aid * AGENT_FIELDS
            s[ao + A_ROW] = d // N
            s[ao + A_COL] = d % N
            v = s[OFF_BOARD + d]
            if v == EXTRA_BOMB:
                s[ao + A_AMMO] = min(s[ao + A_AMMO] + 1, AMMO_CAP)
            elif v == INCR_RANGE:
                s[ao + A_BLAST] = min(s[ao + A_BLAST] + 1, BLAST_CAP)
            elif v == KICK:
                s[ao + A_KICK] = 1

    # ---- 6.9 bomb ticks and explosions ----
    explode = False
    for k in range(nb):
        bo = k * BOMB_FIELDS
        s[OFF_BOMBS + bo + B_LIFE] -= 1
        if s[OFF_BOMBS + bo + B_LIFE] == 0:
            explode = True
        elif s[OFF_BOARD + s[OFF_BOMBS + bo + B_ROW] * N + s[OFF_BOMBS + bo + B_COL]] == FLAMES:
            s[OFF_BOMBS + bo + B_LIFE] = 0
            explode = True
    any_blast = explode
    if explode:
        for z in range(NCELLS):
            ws[_W_BLAST + z] = 0
        while explode:
            explode = False
            for k in range(nb):
                bo = k * BOMB_FIELDS
                if s[OFF_BOMBS + bo + B_LIFE] != 0:
                    continue
                oo = OFF_AGENTS + s[OFF_BOMBS + bo + B_OWNER] * AGENT_FIELDS + A_AMMO
                s[oo] = min(s[oo] + 1, AMMO_CAP)
                br = s[OFF_BOMBS + bo + B_ROW]
                bc = s[OFF_BOMBS + bo + B_COL]
                ws[_W_BLAST + br * N + bc] = 1
                reach = s[OFF_BOMBS + bo + B_BLAST]
                for dr in range(1, 5):
                    for dist in range(1, reach):
                        r = br + _DR[dr] * dist
                        c = bc + _DC[dr] * dist
                        if r < 0 or r >= N or c < 0 or c >= N:
                            break
                        cell = r * N + c
                        v = s[OFF_BOARD + cell]
                        if v == RIGID:
                            break
                        ws[_W_BLAST + cell] = 1
                        if v == WOOD:
                            break
            # remove exploded bombs, keeping the order of the rest
            w = 0
            for k in range(nb):
                bo = k * BOMB_FIELDS
                if s[OFF_BOMBS + bo + B_LIFE] == 0:
                    continue
                if w != k:
                    wo = w * BOMB_FIELDS
                    for f in range(BOMB_FIELDS):
                        s[OFF_BOMBS + wo + f] = s[OFF_BOMBS + bo + f]
                w += 1
            for f in range(w * BOMB_FIELDS, nb * BOMB_FIELDS):
                s[OFF_BOMBS + f] = 0  # freed slots are zero, so equal games have equal state vectors
            nb = w
            s[OFF_NBOMBS] = nb
            for k in range(nb):
                bo = k * BOMB_FIELDS
                if ws[_W_BLAST + s[OFF_BOMBS + bo + B_ROW] * N + s[OFF_BOMBS + bo + B_COL]] != 0:
                    s[OFF_BOMBS + bo + B_LIFE] = 0
                    explode = True

    # ---- 6.10 redraw and deaths ----
    for k in range(nb):
        bo = k * BOMB_FIELDS
        s[OFF_BOARD + s[OFF_BOMBS + bo + B_ROW] * N + s[OFF_BOMBS + bo + B_COL]] = BOMB
    if any_blast:
        added = 0
        for c in range(NCELLS):
            if ws[_W_BLAST + c] != 0:
                s[OFF_FLAMES + 3 * c + 2] += 1
                s[OFF_BOARD + c] = FLAMES
                added += 1
        s[OFF_NFLAMES] += added
    if redraw:
        for c in range(NCELLS):
            if _burning(s, c):
                s[OFF_BOARD + c] = FLAMES
    for i in range(na):
        aid = alive_id0 if i == 0 else alive_id1
        ao = OFF_AGENTS + aid * AGENT_FIELDS
        p = s[ao + A_ROW] * N + s[ao + A_COL]
        if s[OFF_BOARD + p] == FLAMES:
            s[ao + A_ALIVE] = 0
        else:
            s[OFF_BOARD + p] = AGENT0 + aid
    s[OFF_STEP] += 1


@njit(cache=True)
def step(s, a0, a1):
    """Advance ``s`` by one step (allocates a workspace; hot loops should call :func:`step_ws`)."""
    step_ws(s, a0, a1, np.zeros(WORKSPACE_SIZE, dtype=np.int32))


@njit(cache=True, inline="always")
def num_alive(s):
    return (s[OFF_AGENTS + A_ALIVE] != 0) + (s[OFF_AGENTS + AGENT_FIELDS + A_ALIVE] != 0)


@njit(cache=True)
def is_done(s):
    """rules.md §5: done when step_count >= 800 or at most one agent is alive."""
    return s[OFF_STEP] >= MAX_STEPS or num_alive(s) <= 1


@njit(cache=True)
def reward(s, player, tie_mode):
    """The reward ``player`` receives for the step that produced ``s`` (rules.md §5).

    ``tie_mode`` 0 (reference): a double death before step 800 gives 0 to both. 1 (paper): every tie gives -1.
    """
    alive_me = s[OFF_AGENTS + player * AGENT_FIELDS + A_ALIVE] != 0
    n = num_alive(s)
    if n == 1:
        return 1 if alive_me else -1
    if s[OFF_STEP] >= MAX_STEPS:
        return -1
    if n == 0 and tie_mode == TIE_PAPER:
        return -1
    return 0


@njit(cache=True)
def result(s):
    """(result code, winner id): RESULT_INCOMPLETE/WIN/TIE and the winner's id (-1 unless a win)."""
    if not is_done(s):
        return RESULT_INCOMPLETE, -1
    if num_alive(s) == 1:
        return RESULT_WIN, 0 if s[OFF_AGENTS + A_ALIVE] != 0 else 1
    return RESULT_TIE, -1


@njit(cache=True, inline="always")
def copy_state(dst, src):
    """dst[:] = src, for preallocated states."""
    for i in range(STATE_SIZE):
        dst[i] = src[i]
