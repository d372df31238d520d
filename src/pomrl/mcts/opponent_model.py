"""A learned opponent model for the search (``demo.opponent_model: learned``): a small MLP on the opponent's view.

The search is compiled, so the model must run in numba: a one-hidden-layer MLP whose weights are one flat
``float32`` numpy array (layout below), evaluated by :func:`learned_act` inside the tree and the rollouts, and
trained in torch (:mod:`pomrl.mcts.opponent_learner`) on the opponent's real moves (the env's
``opponent_action`` key) in the demonstrator worker. This module is the compiled half and imports no torch.
The model starts uniform (output layer zero), i.e. exactly the paper's random opponent, and drifts towards the
opponent it watches.

**Features** (:func:`opp_features`, sparse: a list of active indices and their values), egocentric around the
modelled player ``seat`` (the opponent; "the other" is the searcher), on a 7x7 window (radius 3, row-major,
``i = (dr + 3) * 7 + (dc + 3)``):

- ``i * 9 + cat``, one per window cell, ``cat``: 0 passage (or the player itself), 1 rigid or off the board,
  2 wood, 3 flames, 4 a power-up, 5 the other player, 6 / 7 / 8 a bomb with life <= 3 / 4..6 / >= 7 (a bomb under
  the player counts as its cell's category; under the other player the player wins);
- ``441 + i``: the cell lies in some bomb's blast (rays on the current board,
  :func:`pomrl.agents.safe_random.blast_cover`);
- ``490 + k``, scalars: the player's ammo > 0, its blast strength / 10, can-kick, and the other player's row and
  column offset / 7 (0 when it is dead).

So ``NUM_FEATURES = 495``, at most ``MAX_ACTIVE = 103`` active (about 50 in play). **Network**: ``h = relu(W1 x +
b1)``, ``logits = W2 h + b2`` (``W1 [H, F]``, ``W2 [6, H]``: two ``nn.Linear`` layers); actions drawn from
``softmax(logits)``. **Flat layout** of ``weights`` (float32): ``W1`` row-major ``[H, F]``, ``b1 [H]``, ``W2``
row-major ``[6, H]``, ``b2 [6]``; length ``H * (F + 7) + 6``, from which the compiled code reads ``H``.

Cost: one action = one feature pass (49 cells, the bombs' blasts) plus ``active * H + 6 * H`` multiply-adds; each
hidden unit is summed in a register over the active features (no hidden vector is stored). The default ``H = 8``
predicts SimpleAgent as well as 16 or 32 units did (about 75% on held-out random-play states; 4 units: 68%) at a
quarter of the cost of 32.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..agents.safe_random import blast_cover
from ..sim.constants import (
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
    BOMB,
    BOMB_FIELDS,
    EXTRA_BOMB,
    FLAMES,
    KICK,
    NCELLS,
    NUM_ACTIONS,
    OFF_AGENTS,
    OFF_BOARD,
    OFF_BOMBS,
    OFF_NBOMBS,
    RIGID,
    WOOD,
    N,
)
from ..sim.rng import uniform

RADIUS = 3
SIDE = 2 * RADIUS + 1
WINDOW = SIDE * SIDE
CATEGORIES = 9
OFF_THREAT = WINDOW * CATEGORIES
OFF_SCALARS = OFF_THREAT + WINDOW
NUM_SCALARS = 5
NUM_FEATURES = OFF_SCALARS + NUM_SCALARS
MAX_ACTIVE = WINDOW + WINDOW + NUM_SCALARS
DEFAULT_HIDDEN = 8

_ONE = np.uint64(1)


def num_weights(hidden: int) -> int:
    """Length of the flat weight array for ``hidden`` units."""
    return hidden * (NUM_FEATURES + 7) + NUM_ACTIONS


@njit(cache=True)
def _bomb_category(life):
    if life <= 3:
        return 6
    if life <= 6:
        return 7
    return 8


@njit(cache=True)
def opp_features(s, seat, idx, val):
    """The active features of player ``seat``'s view (module docstring): writes indices into ``idx`` and values
    into ``val`` (any numeric arrays of >= MAX_ACTIVE slots); returns their number."""
    ao = OFF_AGENTS + seat * AGENT_FIELDS
    oo = OFF_AGENTS + (1 - seat) * AGENT_FIELDS
    r0 = s[ao + A_ROW]
    c0 = s[ao + A_COL]
    other = AGENT0 + 1 - seat
    board = s[OFF_BOARD : OFF_BOARD + NCELLS]
    nb = s[OFF_NBOMBS]
    threat = np.uint64(0)
    for k in range(nb):
        bo = OFF_BOMBS + k * BOMB_FIELDS
        threat |= blast_cover(board, s[bo + B_ROW] * N + s[bo + B_COL], s[bo + B_BLAST])
    n = 0
    for dr in range(-RADIUS, RADIUS + 1):
        for dc in range(-RADIUS, RADIUS + 1):
            i = (dr + RADIUS) * SIDE + dc + RADIUS
            r = r0 + dr
            c = c0 + dc
            if r < 0 or r >= N or c < 0 or c >= N:
                cat = 1
            else:
                q = r * N + c
                v = board[q]
                cat = 0
                if v == RIGID:
                    cat = 1
                elif v == WOOD:
                    cat = 2
                elif v == FLAMES:
                    cat = 3
                elif EXTRA_BOMB <= v <= KICK:
                    cat = 4
                elif v == other:
                    cat = 5
                if v == BOMB or (dr == 0 and dc == 0):
                    for k in range(nb):
                        bo = OFF_BOMBS + k * BOMB_FIELDS
                        if s[bo + B_ROW] == r and s[bo + B_COL] == c:
                            cat = _bomb_category(s[bo + B_LIFE])
                if (threat >> np.uint64(q)) & _ONE:
                    idx[n] = OFF_THREAT + i
                    val[n] = 1.0
                    n += 1
            idx[n] = i * CATEGORIES + cat
            val[n] = 1.0
            n += 1
    if s[ao + A_AMMO] > 0:
        idx[n] = OFF_SCALARS
        val[n] = 1.0
        n += 1
    idx[n] = OFF_SCALARS + 1
    val[n] = min(s[ao + A_BLAST], 10) / 10.0
    n += 1
    if s[ao + A_KICK] != 0:
        idx[n] = OFF_SCALARS + 2
        val[n] = 1.0
        n += 1
    if s[oo + A_ALIVE] != 0:
        idx[n] = OFF_SCALARS + 3
        val[n] = (s[oo + A_ROW] - r0) / 7.0
        n += 1
        idx[n] = OFF_SCALARS + 4
        val[n] = (s[oo + A_COL] - c0) / 7.0
        n += 1
    return n


@njit(cache=True)
def opp_features_dense_batch(states, seats, out):
    """Dense features ``out [B, NUM_FEATURES]`` (float32, zeroed here) of player ``seats[b]`` in ``states[b]``."""
    idx = np.empty(MAX_ACTIVE, dtype=np.int64)
    val = np.empty(MAX_ACTIVE, dtype=np.float32)
    for b in range(states.shape[0]):
        for f in range(out.shape[1]):
            out[b, f] = 0.0
        n = opp_features(states[b], seats[b], idx, val)
        for i in range(n):
            out[b, idx[i]] += val[i]


@njit(cache=True, inline="always")
def _unit(w, row, bias, idx, val, n):
    """A hidden unit after the ReLU: ``relu(w[bias] + sum_i val[i] * w[row + idx[i]])`` (its ``W1`` row starts
    at ``row``, its ``b1`` entry is ``w[bias]``)."""
    acc = w[bias]
    for i in range(n):
        acc += val[i] * w[row + idx[i]]
    return max(acc, np.float32(0.0))


@njit(cache=True)
def learned_logits6(s, seat, w, idx, val):
    """The model's 6 logits (a tuple) for player ``seat`` in ``s``: flat weights ``w``, feature scratch ``idx``
    (int64) / ``val`` (float32) of MAX_ACTIVE slots."""
    hidden = (w.shape[0] - NUM_ACTIONS) // (NUM_FEATURES + 7)
    n = opp_features(s, seat, idx, val)
    ow2 = (NUM_FEATURES + 1) * hidden
    ob2 = ow2 + NUM_ACTIONS * hidden
    l0, l1, l2, l3, l4, l5 = w[ob2], w[ob2 + 1], w[ob2 + 2], w[ob2 + 3], w[ob2 + 4], w[ob2 + 5]
    for j in range(hidden):
        h = _unit(w, j * NUM_FEATURES, NUM_FEATURES * hidden + j, idx, val, n)
        if h > 0.0:
            l0 += h * w[ow2 + j]
            l1 += h * w[ow2 + hidden + j]
            l2 += h * w[ow2 + 2 * hidden + j]
            l3 += h * w[ow2 + 3 * hidden + j]
            l4 += h * w[ow2 + 4 * hidden + j]
            l5 += h * w[ow2 + 5 * hidden + j]
    return l0, l1, l2, l3, l4, l5


@njit(cache=True)
def learned_act(s, seat, w, idx, val, rng):
    """An action of player ``seat`` drawn from the model's softmax (one ``uniform`` from ``rng``)."""
    lg = learned_logits6(s, seat, w, idx, val)
    m = max(max(max(lg[0], lg[1]), max(lg[2], lg[3])), max(lg[4], lg[5]))
    e0 = math.exp(lg[0] - m)
    e1 = math.exp(lg[1] - m)
    e2 = math.exp(lg[2] - m)
    e3 = math.exp(lg[3] - m)
    e4 = math.exp(lg[4] - m)
    e5 = math.exp(lg[5] - m)
    u = uniform(rng) * (e0 + e1 + e2 + e3 + e4 + e5)
    acc = e0
    if u < acc:
        return 0
    acc += e1
    if u < acc:
        return 1
    acc += e2
    if u < acc:
        return 2
    acc += e3
    if u < acc:
        return 3
    acc += e4
    if u < acc:
        return 4
    return 5


@njit(cache=True)
def learned_logits_batch(states, seats, w, out):
    """:func:`learned_logits6` for every game into ``out [B, 6]``."""
    idx = np.empty(MAX_ACTIVE, dtype=np.int64)
    val = np.empty(MAX_ACTIVE, dtype=np.float32)
    for b in range(states.shape[0]):
        lg = learned_logits6(states[b], seats[b], w, idx, val)
        for o in range(NUM_ACTIONS):
            out[b, o] = lg[o]
