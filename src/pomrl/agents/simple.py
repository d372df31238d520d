"""SimpleAgent (rules.md §9.1), compiled with numba, on the flat sim state, from either seat.

The observation SimpleAgent reads is derived from the state (rules.md §7): the board (the agent's own cell shows
its agent code even when it stands on its bomb, exactly as the sim stores it), its position, ammo and blast
strength, the enemy code ``10 + (1 - seat)``, and the ``bomb_blast_strength`` map built from the bomb list (a
later bomb on the same cell overwrites an earlier one, as the reference's observation does). The bomb list the
agent uses is every cell of that map with a strength > 0, in row-major order.

One decision function, :func:`simple_act`, serves play and replay: every random draw goes through
:func:`pomrl.agents.draws.draw` (``rand()`` = ``draw(src, 0)``, ``choice(n)`` = ``floor(draw(src, n) * n)``),
which reads a live stream or a recorded tape. Per-game memory (up to 6 recent positions, the previous chase
direction) lives in the persistent part of ``mem``; BFS arrays and the bomb map use its scratch part
(:mod:`pomrl.agents.memory`), so a decision allocates nothing.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pomrl.sim.constants import (
    A_ALIVE,
    A_AMMO,
    A_BLAST,
    A_COL,
    A_ROW,
    AGENT0,
    AGENT_FIELDS,
    B_BLAST,
    B_COL,
    B_ROW,
    BOMB_ACTION,
    BOMB_FIELDS,
    DOWN,
    EXTRA_BOMB,
    FLAMES,
    FOG,
    KICK,
    LEFT,
    NCELLS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_NBOMBS,
    PASSAGE,
    RIGHT,
    RIGID,
    STOP,
    UP,
    WOOD,
    N,
)
from pomrl.sim.core import COL_DELTA, ROW_DELTA, neighbour

from .draws import choice, draw
from .memory import (
    MEM_NRECENT,
    MEM_PREV_DIR,
    MEM_RECENT,
    RECENT_LEN,
    SCR_BBS,
    SCR_DIST,
    SCR_PREV,
    SCR_QUEUE,
    SCR_SEEN,
    SCR_SMALL,
)

BFS_DEPTH = 10
NOT_IN = -1  # the cell is not in the BFS dict (outside the depth window, or Fog/Rigid/Flames)
INF = 10000  # in the dict but unreachable

_DR = ROW_DELTA
_DC = COL_DELTA
_WANDER_ORDER = np.array([STOP, LEFT, RIGHT, UP, DOWN], dtype=np.int64)
_ON_BOMB_ORDER = np.array([RIGHT, LEFT, UP, DOWN], dtype=np.int64)


@njit(cache=True, inline="always")
def _passable(v, enemy):
    """rules.md §9.1 ``passable``: an agent code, a power-up or Passage, and not the enemy."""
    return ((AGENT0 <= v <= 13) or (EXTRA_BOMB <= v <= KICK) or v == PASSAGE) and v != enemy


_next = neighbour  # the cell one step from ``cell`` in direction ``d`` (0..4), or -1 off the board


@njit(cache=True)
def _maybe_bomb(ammo, bs, board, dist, me):
    """rules.md §9.1 ``maybe_bomb``: ammo left and a reachable Passage outside the bomb's cross."""
    if ammo < 1:
        return False
    mr = me // N
    mc = me % N
    for p in range(NCELLS):
        d = dist[p]
        if d == NOT_IN or board[p] != PASSAGE or d == INF:
            continue
        if d > bs:
            return True
        if p // N != mr and p % N != mc:
            return True
    return False


@njit(cache=True)
def _nearest(board, dist, code_lo, code_hi, radius):
    """rules.md §9.1 ``nearest``: codes in order, cells row-major, ``<=`` so a later tie wins; -1 if none."""
    best = -1
    bd = INF + 1
    for code in range(code_lo, code_hi + 1):
        for p in range(NCELLS):
            d = dist[p]
            if d == NOT_IN or board[p] != code:
                continue
            if d <= radius and d <= bd:
                best = p
                bd = d
    return best


@njit(cache=True)
def _toward(prev, me, p):
    """rules.md §9.1 ``toward``: the first step (direction 1..4) on the BFS path to ``p``; 0 if ``p`` is -1."""
    if p < 0:
        return 0
    x = p
    while prev[x] != me:
        x = prev[x]
    dr = x // N - me // N
    dc = x % N - me % N
    if dr == -1:
        return UP
    if dr == 1:
        return DOWN
    if dc == -1:
        return LEFT
    if dc == 1:
        return RIGHT
    return STOP


@njit(cache=True)
def _line_safe(bbs, me, d):
    """rules.md §9.1 ``line_safe``: no bomb's row/column cross of radius blast_strength covers ``me + d``."""
    x = me // N + _DR[d]
    y = me % N + _DC[d]
    for p in range(NCELLS):
        b = bbs[p]
        if b <= 0:
            continue
        bx = p // N
        by = p % N
        if (x == bx and abs(by - y) <= b) or (y == by and abs(bx - x) <= b):
            return False
    return True


@njit(cache=True)
def _not_stuck(board, enemy, me, n, rng_, seen, queue):
    """True iff the cells reachable from ``n`` (``me`` blocked, as if it held a bomb) include one off n's
    row and column, or one farther than ``rng_`` (Manhattan) from ``n``."""
    for i in range(NCELLS):
        seen[i] = 0
    nr = n // N
    nc = n % N
    seen[n] = 1
    queue[0] = n
    head = 0
    tail = 1
    while head < tail:
        p = queue[head]
        head += 1
        pr = p // N
        pc = p % N
        if pr != nr and pc != nc:
            return True
        if abs(pr - nr) + abs(pc - nc) > rng_:
            return True
        for d in range(1, 5):
            q = _next(p, d)
            if q < 0 or seen[q] != 0 or q == me or not _passable(board[q], enemy):
                continue
            seen[q] = 1
            queue[tail] = q
            tail += 1
    return False


@njit(cache=True, inline="always")
def _add_unsafe(udir, urange, nun, d, b):
    """unsafe[d] = max(unsafe.get(d, 0), b) on an insertion-ordered map of ``nun`` entries; the new size."""
    for i in range(nun):
        if udir[i] == d:
            if b > urange[i]:
                urange[i] = b
            return nun
    udir[nun] = d
    urange[nun] = b
    return nun + 1


@njit(cache=True)
def _escape(board, enemy, me, udir, urange, nun, mem, src):
    """rules.md §9.1 ``find_safe`` followed by ``choice``: the escape action when a bomb threatens us."""
    seen = mem[SCR_SEEN : SCR_SEEN + NCELLS]
    queue = mem[SCR_QUEUE : SCR_QUEUE + NCELLS]
    safe = mem[SCR_SMALL + 8 : SCR_SMALL + 13]
    nsafe = 0
    if nun == 4:
        for i in range(4):
            n = _next(me, udir[i])
            if n < 0 or not _passable(board[n], enemy):
                continue
            if _not_stuck(board=board, enemy=enemy, me=me, n=n, rng_=urange[i], seen=seen, queue=queue):
                choice(src, 1)  # the reference draws even from a one-element list
                return udir[i]
        choice(src, 1)
        return STOP
    disallowed = 0  # bit mask over directions
    for d in range(1, 5):
        t = _next(me, d)
        if t < 0:
            disallowed |= 1 << d
            continue
        is_unsafe = False
        for i in range(nun):
            if udir[i] == d:
                is_unsafe = True
        if is_unsafe:
            continue
        v = board[t]
        if _passable(v, enemy) or v == FOG:
            safe[nsafe] = d
            nsafe += 1
    if nsafe == 0:
        for i in range(nun):
            if not (disallowed >> udir[i]) & 1:
                safe[nsafe] = udir[i]
                nsafe += 1
    if nsafe == 0:
        safe[0] = STOP
        nsafe = 1
    return safe[choice(src, nsafe)]


@njit(cache=True)
def simple_act(s, seat, mem, src):
    """The SimpleAgent action (0..5) of agent ``seat`` in state ``s`` (rules.md §9.1, steps A-H).

    ``mem``: this agent's memory row for the game (see :mod:`pomrl.agents.memory`); ``src``: the uniform
    source of :mod:`pomrl.agents.draws`. A dead agent returns Stop without drawing.
    """
    ao = OFF_AGENTS + seat * AGENT_FIELDS
    if s[ao + A_ALIVE] == 0:
        return STOP
    board = s[OFF_BOARD : OFF_BOARD + NCELLS]
    mr = np.int64(s[ao + A_ROW])
    mc = np.int64(s[ao + A_COL])
    me = mr * N + mc
    ammo = s[ao + A_AMMO]
    bs = s[ao + A_BLAST]
    enemy = AGENT0 + 1 - seat
    dist = mem[SCR_DIST : SCR_DIST + NCELLS]
    prev = mem[SCR_PREV : SCR_PREV + NCELLS]
    queue = mem[SCR_QUEUE : SCR_QUEUE + NCELLS]
    bbs = mem[SCR_BBS : SCR_BBS + NCELLS]
    udir = mem[SCR_SMALL : SCR_SMALL + 4]
    urange = mem[SCR_SMALL + 4 : SCR_SMALL + 8]

    # the observation's bomb_blast_strength map
    for p in range(NCELLS):
        bbs[p] = 0
    for k in range(s[OFF_NBOMBS]):
        bo = OFF_BOMBS + k * BOMB_FIELDS
        bbs[s[bo + B_ROW] * N + s[bo + B_COL]] = s[bo + B_BLAST]

    # ---- A: BFS with random tie-breaks ----
    for p in range(NCELLS):
        v = board[p]
        if abs(p // N - mr) + abs(p % N - mc) > BFS_DEPTH or v == FOG or v == RIGID or v == FLAMES:
            dist[p] = NOT_IN
            continue
        prev[p] = -1
        dist[p] = 0 if p == me else INF
    queue[0] = me
    head = 0
    tail = 1
    while head < tail:
        p = queue[head]
        head += 1
        if not _passable(board[p], enemy):
            continue
        val = dist[p] + 1
        for d in range(1, 5):
            q = _next(p, d)
            if q < 0 or dist[q] == NOT_IN:
                continue
            if val < dist[q]:
                dist[q] = val
                prev[q] = p
                queue[tail] = q
                tail += 1
            elif val == dist[q] and draw(src, 0) < 0.5:
                prev[q] = p

    # ---- B: danger check ----
    nun = 0
    for p in range(NCELLS):
        b = bbs[p]
        if b <= 0:
            continue
        d = dist[p]
        if d == NOT_IN or d > b:
            continue
        if p == me:
            for j in range(4):
                nun = _add_unsafe(udir, urange, nun, _ON_BOMB_ORDER[j], b)
        elif p // N == mr:
            nun = _add_unsafe(udir, urange, nun, RIGHT if mc < p % N else LEFT, b)
        elif p % N == mc:
            nun = _add_unsafe(udir, urange, nun, DOWN if mr < p // N else UP, b)
    if nun > 0:
        return _escape(board=board, enemy=enemy, me=me, udir=udir, urange=urange, nun=nun, mem=mem, src=src)

    # ---- C: bomb an adjacent enemy ----
    adjacent = False
    for p in range(NCELLS):
        if board[p] == enemy and dist[p] == 1:
            adjacent = True
    if adjacent and _maybe_bomb(ammo=ammo, bs=bs, board=board, dist=dist, me=me):
        return BOMB_ACTION

    # ---- D: chase the enemy ----
    dr = _toward(prev, me, _nearest(board, dist, enemy, enemy, 3))
    if dr != 0 and (dr != mem[MEM_PREV_DIR] or draw(src, 0) < 0.5):
        mem[MEM_PREV_DIR] = dr
        return dr

    # ---- E: grab a power-up ----
    dr = _toward(prev, me, _nearest(board, dist, EXTRA_BOMB, KICK, 2))
    if dr != 0:
        return dr

    # ---- F: wood next to me ----
    if _toward(prev, me, _nearest(board, dist, WOOD, WOOD, 1)) != 0:
        return BOMB_ACTION if _maybe_bomb(ammo=ammo, bs=bs, board=board, dist=dist, me=me) else STOP

    # ---- G: walk toward wood ----
    dr = _toward(prev, me, _nearest(board, dist, WOOD, WOOD, 2))
    if dr != 0 and _line_safe(bbs, me, dr):
        return dr

    # ---- H: wander ----
    ds = mem[SCR_SMALL + 8 : SCR_SMALL + 13]
    nds = 0
    for j in range(5):
        d = _WANDER_ORDER[j]
        t = _next(me, d)
        if t >= 0 and _passable(board[t], enemy) and _line_safe(bbs, me, d):
            ds[nds] = d
            nds += 1
    nrec = mem[MEM_NRECENT]
    nf = 0
    for j in range(nds):
        t = _next(me, ds[j])
        seen_before = False
        for i in range(nrec):
            if mem[MEM_RECENT + i] == t:
                seen_before = True
        if not seen_before:
            nf += 1
    if nf > 0:
        k = 0
        for j in range(nds):
            t = _next(me, ds[j])
            seen_before = False
            for i in range(nrec):
                if mem[MEM_RECENT + i] == t:
                    seen_before = True
            if not seen_before:
                ds[k] = ds[j]
                k += 1
        nds = k
    if nds > 1:
        k = 0
        for j in range(nds):
            if ds[j] != STOP:
                ds[k] = ds[j]
                k += 1
        nds = k
    if nds == 0:
        ds[0] = STOP
        nds = 1
    # recent = (recent + [me])[-6:]
    if nrec < RECENT_LEN:
        mem[MEM_RECENT + nrec] = me
        mem[MEM_NRECENT] = nrec + 1
    else:
        for i in range(RECENT_LEN - 1):
            mem[MEM_RECENT + i] = mem[MEM_RECENT + i + 1]
        mem[MEM_RECENT + RECENT_LEN - 1] = me
    return ds[choice(src, nds)]
