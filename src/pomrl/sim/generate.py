"""Board generation and reset (rules.md §3), compiled, with an explicit random stream.

The reference draws from CPython's ``random`` over a set, which cannot be reproduced bit-exactly anywhere else
(rules.md §3); we reproduce its *distribution*: rigid then wood walls placed as 8 uniform mirrored pairs each over
the off-diagonal cells minus the breathing room, rejected until at most 4 passages are unreachable from (6,6);
then 10 distinct wood cells, chosen uniformly, each hide a power-up drawn uniformly from {6, 7, 8}.

Start modes: ``reference`` keeps agent 0 at (1,1) and agent 1 at (6,6); ``random_corners`` (the paper) then maps
the whole board through one of the 8 symmetries of the square, drawn uniformly, so that each agent starts in a
uniformly random corner (the two agents always start in opposite corners).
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
    AGENT1,
    AGENT_FIELDS,
    INIT_AMMO,
    INIT_BLAST,
    NCELLS,
    NUM_ITEMS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_ITEMS,
    PASSAGE,
    RIGID,
    START_RANDOM_CORNERS,
    STATE_SIZE,
    WOOD,
    N,
)
from .rng import randint

# the 8 "breathing room" cells that never get walls
_BREATHING = np.array([1 * 8 + 2, 1 * 8 + 3, 2 * 8 + 1, 3 * 8 + 1, 6 * 8 + 5, 6 * 8 + 4, 5 * 8 + 6, 4 * 8 + 6])


def _candidate_cells() -> np.ndarray:
    out = []
    for r in range(N):
        for c in range(N):
            if r != c and (r * N + c) not in set(_BREATHING.tolist()):
                out.append(r * N + c)
    return np.array(out, dtype=np.int64)


_CANDIDATES = _candidate_cells()  # 48 cells


@njit(cache=True)
def _unreachable_passages(board):
    seen = np.zeros(NCELLS, dtype=np.bool_)
    stack = np.empty(NCELLS, dtype=np.int64)
    start = 6 * N + 6
    seen[start] = True
    stack[0] = start
    top = 1
    while top > 0:
        top -= 1
        p = stack[top]
        r = p // N
        c = p % N
        for k in range(4):
            rr = r + (-1 if k == 0 else (1 if k == 1 else 0))
            cc = c + (-1 if k == 2 else (1 if k == 3 else 0))
            if rr < 0 or rr >= N or cc < 0 or cc >= N:
                continue
            q = rr * N + cc
            if seen[q] or board[q] == RIGID:
                continue
            seen[q] = True
            stack[top] = q
            top += 1
    n = 0
    for q in range(NCELLS):
        if board[q] == PASSAGE and not seen[q]:
            n += 1
    return n


@njit(cache=True)
def _place_pairs(board, avail, navail, code, rng):
    for _ in range(8):
        j = randint(rng, navail)
        cell = avail[j]
        mirror = (cell % N) * N + cell // N
        board[cell] = code
        board[mirror] = code
        # remove cell and its mirror from the available list (order is irrelevant to the distribution)
        navail -= 1
        avail[j] = avail[navail]
        for x in range(navail):
            if avail[x] == mirror:
                navail -= 1
                avail[x] = avail[navail]
                break
    return navail


@njit(cache=True)
def _transform(r, c, t):
    """One of the 8 symmetries of the square (t = 0 is the identity)."""
    m = N - 1
    if t == 0:
        return r, c
    if t == 1:
        return c, m - r  # rotate 90
    if t == 2:
        return m - r, m - c  # rotate 180
    if t == 3:
        return m - c, r  # rotate 270
    if t == 4:
        return r, m - c  # mirror columns
    if t == 5:
        return m - r, c  # mirror rows
    if t == 6:
        return c, r  # transpose
    return m - c, m - r  # anti-transpose


@njit(cache=True)
def reset(s, rng, start_mode):
    """Fill ``s`` with a freshly generated game (rules.md §3) drawn from stream ``rng``."""
    board = s[OFF_BOARD : OFF_BOARD + NCELLS]
    avail = np.empty(_CANDIDATES.shape[0], dtype=np.int64)
    while True:
        board[:] = PASSAGE
        board[1 * N + 1] = AGENT0
        board[6 * N + 6] = AGENT1
        avail[:] = _CANDIDATES
        navail = _place_pairs(board, avail, avail.shape[0], RIGID, rng)
        _place_pairs(board, avail, navail, WOOD, rng)
        if _unreachable_passages(board) <= 4:
            break
    # items: 10 distinct wood cells, uniformly (partial Fisher-Yates over the wood cells)
    for i in range(OFF_ITEMS, STATE_SIZE):
        s[i] = 0
    wood = np.empty(NCELLS, dtype=np.int64)
    nw = 0
    for q in range(NCELLS):
        if board[q] == WOOD:
            wood[nw] = q
            nw += 1
    for i in range(NUM_ITEMS):
        j = i + randint(rng, nw - i)
        tmp = wood[i]
        wood[i] = wood[j]
        wood[j] = tmp
        s[OFF_ITEMS + wood[i]] = 6 + randint(rng, 3)
    if start_mode == START_RANDOM_CORNERS:
        t = randint(rng, 8)
        if t != 0:
            old = s[OFF_BOARD : OFF_ITEMS + NCELLS].copy()
            for r in range(N):
                for c in range(N):
                    rr, cc = _transform(r, c, t)
                    s[OFF_BOARD + rr * N + cc] = old[r * N + c]
                    s[OFF_ITEMS + rr * N + cc] = old[NCELLS + r * N + c]
    for q in range(NCELLS):
        v = board[q]
        if v == AGENT0 or v == AGENT1:
            ao = OFF_AGENTS + (v - AGENT0) * AGENT_FIELDS
            s[ao + A_ALIVE] = 1
            s[ao + A_ROW] = q // N
            s[ao + A_COL] = q % N
            s[ao + A_AMMO] = INIT_AMMO
            s[ao + A_BLAST] = INIT_BLAST
            s[ao + A_KICK] = 0
