"""The learner's view of one game: 28 float32 planes of 8x8 for one seat, an opponent tracker, and an action mask.

Everything here is numba-compiled and works on the flat ``int16`` state of :mod:`pomrl.sim.constants`. The planes
are seat-relative: "self" is the seat being featurized, "enemy" the other one. Every value lies in [0, 1].

Planes (index: content, scaling; the full table with the reasoning is in ``docs/features.md``)::

     0 passage            board == Passage                                   0/1
     1 rigid              board == Rigid                                     0/1
     2 wood               board == Wood                                      0/1
     3 extra-bomb         board == ExtraBomb (power-up in the open)          0/1
     4 incr-range         board == IncrRange                                 0/1
     5 kick               board == Kick                                      0/1
     6 bomb life          life / 10 at each bomb cell (a laid bomb shows 0.9) min(life, 10) / 10
     7 bomb blast         blast_strength / 10 at each bomb cell              min(bs, 10) / 10
     8 bomb moving up     1 where a bomb moves Up                            0/1
     9 bomb moving down
    10 bomb moving left
    11 bomb moving right
    12 flame life         (life + 1) / 3 of the youngest flame on the cell   1/3, 2/3, 1
    13 self position      1 at the seat's cell (if alive)                    0/1
    14 enemy position     1 at the enemy's cell (if alive)                   0/1
    15 time               step_count / 800 everywhere                        min(step, 800) / 800
    16 + 3*slot + 0       agent slot ammo / 10 everywhere                    min(ammo, 10) / 10
    16 + 3*slot + 1       agent slot blast strength / 10 everywhere          min(bs, 10) / 10
    16 + 3*slot + 2       agent slot can-kick everywhere                     0/1
                          slot 0 = self (exact), slot 1 = enemy (tracked), slots 2, 3 = zero (4-player layout)

The enemy's ammo, blast strength and kick are not shown to a Pommerman agent; they come from the tracker
(:func:`update_tracker`), which learns them from what the observer sees between two consecutive states.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..sim.constants import (
    A_ALIVE,
    A_AMMO,
    A_BLAST,
    A_COL,
    A_KICK,
    A_ROW,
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
    EXTRA_BOMB,
    INCR_RANGE,
    INIT_AMMO,
    INIT_BLAST,
    KICK,
    MAX_STEPS,
    NCELLS,
    NUM_ACTIONS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_FLAMES,
    OFF_NBOMBS,
    OFF_STEP,
    PASSAGE,
    RIGID,
    WOOD,
    N,
)

NUM_PLANES = 28
PLANE_NAMES = (
    "passage",
    "rigid",
    "wood",
    "extra_bomb",
    "incr_range",
    "kick",
    "bomb_life",
    "bomb_blast",
    "bomb_moving_up",
    "bomb_moving_down",
    "bomb_moving_left",
    "bomb_moving_right",
    "flame_life",
    "self_position",
    "enemy_position",
    "time",
    "self_ammo",
    "self_blast",
    "self_kick",
    "enemy_ammo",
    "enemy_blast",
    "enemy_kick",
    "agent2_ammo",
    "agent2_blast",
    "agent2_kick",
    "agent3_ammo",
    "agent3_blast",
    "agent3_kick",
)
P_PASSAGE, P_RIGID, P_WOOD, P_EXTRA_BOMB, P_INCR_RANGE, P_KICK = 0, 1, 2, 3, 4, 5
P_BOMB_LIFE, P_BOMB_BLAST, P_BOMB_DIR = 6, 7, 8  # P_BOMB_DIR + (dir - 1) for dir 1..4
P_FLAME_LIFE, P_SELF, P_ENEMY, P_TIME, P_AGENTS = 12, 13, 14, 15, 16
BOMB_LIFE_SCALE = 10.0
BLAST_SCALE = float(BLAST_CAP)
AMMO_SCALE = float(AMMO_CAP)
TIME_SCALE = float(MAX_STEPS)

# tracker layout: what one observer knows about its enemy (int16[TRACKER_SIZE])
TRACKER_SIZE = 4
T_EXTRA_BOMBS = 0  # ExtraBomb pick-ups the enemy was seen making
T_BLAST = 1  # enemy blast strength: 2 + IncrRange pick-ups seen, raised to the strength of any bomb it laid
T_KICK = 2  # 1 once the enemy was seen picking up Kick or kicking a bomb
T_AMMO = 3  # enemy ammo estimate: 1 + ExtraBomb pick-ups - its bombs on the board, clipped to [0, 10]

# board code -> one-hot plane (or -1)
_BOARD_PLANE = np.full(16, -1, dtype=np.int64)
_BOARD_PLANE[PASSAGE] = P_PASSAGE
_BOARD_PLANE[RIGID] = P_RIGID
_BOARD_PLANE[WOOD] = P_WOOD
_BOARD_PLANE[EXTRA_BOMB] = P_EXTRA_BOMB
_BOARD_PLANE[INCR_RANGE] = P_INCR_RANGE
_BOARD_PLANE[KICK] = P_KICK


@njit(cache=True)
def reset_tracker(tracker):
    """Set a tracker (int16[TRACKER_SIZE]) to what every agent knows at a game start (ammo 1, blast 2, no kick)."""
    tracker[T_EXTRA_BOMBS] = 0
    tracker[T_BLAST] = INIT_BLAST
    tracker[T_KICK] = 0
    tracker[T_AMMO] = INIT_AMMO


@njit(cache=True)
def update_tracker(tracker, prev_state, state, seat):
    """Update what ``seat`` knows about its enemy after the step ``prev_state -> state``.

    Only what an observer sees is used: the enemy moving onto a power-up shown on the previous board
    (ExtraBomb, IncrRange, Kick), the enemy entering a cell that held a still bomb (a kick), and the bombs the
    enemy laid that are still on the board (their count and blast strength; the observer saw each laid at the
    enemy's cell and follows it, which the state's ``owner`` field records).
    """
    e = 1 - seat
    eo = OFF_AGENTS + e * AGENT_FIELDS
    if prev_state[eo + A_ALIVE] != 0:
        p0 = prev_state[eo + A_ROW] * N + prev_state[eo + A_COL]
        p1 = state[eo + A_ROW] * N + state[eo + A_COL]
        if p1 != p0:
            v = prev_state[OFF_BOARD + p1]
            if v == EXTRA_BOMB:
                if tracker[T_EXTRA_BOMBS] < 100:
                    tracker[T_EXTRA_BOMBS] += 1
            elif v == INCR_RANGE:
                if tracker[T_BLAST] < BLAST_CAP:
                    tracker[T_BLAST] += 1
            elif v == KICK:
                tracker[T_KICK] = 1
            elif v == BOMB:
                # entering a cell that showed a bomb needs a kick, unless the bomb was moving away
                for k in range(prev_state[OFF_NBOMBS]):
                    bo = OFF_BOMBS + k * BOMB_FIELDS
                    if prev_state[bo + B_ROW] * N + prev_state[bo + B_COL] == p1 and prev_state[bo + B_DIR] == 0:
                        tracker[T_KICK] = 1
                        break
    in_flight = 0
    for k in range(state[OFF_NBOMBS]):
        bo = OFF_BOMBS + k * BOMB_FIELDS
        if state[bo + B_OWNER] == e:
            in_flight += 1
            if state[bo + B_BLAST] > tracker[T_BLAST]:
                tracker[T_BLAST] = min(state[bo + B_BLAST], BLAST_CAP)
    ammo = INIT_AMMO + tracker[T_EXTRA_BOMBS] - in_flight
    tracker[T_AMMO] = max(0, min(ammo, AMMO_CAP))


@njit(cache=True, inline="always")
def _fill(flat, plane, value):
    base = plane * NCELLS
    for c in range(NCELLS):
        flat[base + c] = value


@njit(cache=True)
def featurize_flat(state, tracker, seat, flat):
    """:func:`featurize` into a flat float32 view of length 28 * 64 (plane-major, cell = row * 8 + col)."""
    for i in range(NUM_PLANES * NCELLS):
        flat[i] = 0.0
    for c in range(NCELLS):
        p = _BOARD_PLANE[state[OFF_BOARD + c]]
        if p >= 0:
            flat[p * NCELLS + c] = 1.0
        fo = OFF_FLAMES + 3 * c
        if state[fo + 2] > 0:
            flat[P_FLAME_LIFE * NCELLS + c] = 1.0
        elif state[fo + 1] > 0:
            flat[P_FLAME_LIFE * NCELLS + c] = 2.0 / 3.0
        elif state[fo] > 0:
            flat[P_FLAME_LIFE * NCELLS + c] = 1.0 / 3.0
    for k in range(state[OFF_NBOMBS]):
        bo = OFF_BOMBS + k * BOMB_FIELDS
        c = state[bo + B_ROW] * N + state[bo + B_COL]
        life = min(state[bo + B_LIFE], 10) / BOMB_LIFE_SCALE
        if life > flat[P_BOMB_LIFE * NCELLS + c]:
            flat[P_BOMB_LIFE * NCELLS + c] = life
        bs = min(state[bo + B_BLAST], BLAST_CAP) / BLAST_SCALE
        if bs > flat[P_BOMB_BLAST * NCELLS + c]:
            flat[P_BOMB_BLAST * NCELLS + c] = bs
        d = state[bo + B_DIR]
        if d >= 1 and d <= 4:
            flat[(P_BOMB_DIR + d - 1) * NCELLS + c] = 1.0
    so = OFF_AGENTS + seat * AGENT_FIELDS
    eo = OFF_AGENTS + (1 - seat) * AGENT_FIELDS
    if state[so + A_ALIVE] != 0:
        flat[P_SELF * NCELLS + state[so + A_ROW] * N + state[so + A_COL]] = 1.0
    if state[eo + A_ALIVE] != 0:
        flat[P_ENEMY * NCELLS + state[eo + A_ROW] * N + state[eo + A_COL]] = 1.0
    _fill(flat, P_TIME, min(state[OFF_STEP], MAX_STEPS) / TIME_SCALE)
    _fill(flat, P_AGENTS + 0, min(max(state[so + A_AMMO], 0), AMMO_CAP) / AMMO_SCALE)
    _fill(flat, P_AGENTS + 1, min(max(state[so + A_BLAST], 0), BLAST_CAP) / BLAST_SCALE)
    _fill(flat, P_AGENTS + 2, 1.0 if state[so + A_KICK] != 0 else 0.0)
    _fill(flat, P_AGENTS + 3, min(max(tracker[T_AMMO], 0), AMMO_CAP) / AMMO_SCALE)
    _fill(flat, P_AGENTS + 4, min(max(tracker[T_BLAST], 0), BLAST_CAP) / BLAST_SCALE)
    _fill(flat, P_AGENTS + 5, 1.0 if tracker[T_KICK] != 0 else 0.0)


@njit(cache=True)
def featurize(state, tracker, seat, out_planes):
    """Write the 28 planes of ``seat`` (0/1) for ``state`` into ``out_planes`` (float32 [28, 8, 8], C-contiguous).

    ``tracker`` is that seat's tracker (int16[TRACKER_SIZE]), updated on every step with :func:`update_tracker`.
    """
    featurize_flat(state, tracker, seat, out_planes.reshape(NUM_PLANES * NCELLS))


@njit(cache=True)
def action_mask(state, seat, out6):
    """Write into ``out6`` (bool[6]) the actions of ``seat`` that are not obviously pointless.

    Stop is always allowed. A move is masked when its target is off the board, Rigid or Wood (the sim turns it
    into Stop). Bomb is masked when the agent has no ammo or already stands on a bomb. A dead agent may only Stop.
    """
    for a in range(NUM_ACTIONS):
        out6[a] = False
    out6[0] = True
    ao = OFF_AGENTS + seat * AGENT_FIELDS
    if state[ao + A_ALIVE] == 0:
        return
    r = state[ao + A_ROW]
    c = state[ao + A_COL]
    for a in range(1, 5):
        rr = r + (-1 if a == 1 else (1 if a == 2 else 0))
        cc = c + (-1 if a == 3 else (1 if a == 4 else 0))
        if rr < 0 or rr >= N or cc < 0 or cc >= N:
            continue
        v = state[OFF_BOARD + rr * N + cc]
        out6[a] = v != RIGID and v != WOOD
    if state[ao + A_AMMO] > 0:
        p = r * N + c
        free = True
        for k in range(state[OFF_NBOMBS]):
            bo = OFF_BOMBS + k * BOMB_FIELDS
            if state[bo + B_ROW] * N + state[bo + B_COL] == p:
                free = False
                break
        out6[5] = free


@njit(cache=True)
def reset_tracker_batch(trackers, mask):
    """:func:`reset_tracker` for every row ``b`` of ``trackers`` ([B, TRACKER_SIZE]) with ``mask[b]`` true."""
    for b in range(trackers.shape[0]):
        if mask[b]:
            reset_tracker(trackers[b])


@njit(cache=True)
def update_tracker_batch(trackers, prev_states, states, seats):
    """:func:`update_tracker` for every game: trackers [B, T], prev_states / states [B, S], seats [B]."""
    for b in range(trackers.shape[0]):
        update_tracker(trackers[b], prev_states[b], states[b], seats[b])


@njit(cache=True)
def featurize_batch(states, trackers, seats, out):
    """:func:`featurize` for every game into ``out`` (float32 [B, 28, 8, 8], C-contiguous)."""
    flat = out.reshape(out.shape[0], NUM_PLANES * NCELLS)
    for b in range(states.shape[0]):
        featurize_flat(states[b], trackers[b], seats[b], flat[b])


@njit(cache=True)
def action_mask_batch(states, seats, out):
    """:func:`action_mask` for every game into ``out`` (bool [B, 6])."""
    for b in range(states.shape[0]):
        action_mask(states[b], seats[b], out[b])


def new_tracker() -> np.ndarray:
    """A fresh tracker (int16[TRACKER_SIZE]) in its game-start state."""
    t = np.zeros(TRACKER_SIZE, dtype=np.int16)
    reset_tracker(t)
    return t


def new_trackers(n: int) -> np.ndarray:
    """``n`` fresh trackers, [n, TRACKER_SIZE] int16."""
    t = np.zeros((n, TRACKER_SIZE), dtype=np.int16)
    reset_tracker_batch(t, np.ones(n, dtype=np.bool_))
    return t


def new_planes(n: int | None = None) -> np.ndarray:
    """A zeroed float32 planes buffer: [28, 8, 8], or [n, 28, 8, 8] when ``n`` is given."""
    shape = (NUM_PLANES, N, N) if n is None else (n, NUM_PLANES, N, N)
    return np.zeros(shape, dtype=np.float32)
