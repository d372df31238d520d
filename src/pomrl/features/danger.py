"""Danger planes (``model.danger_planes``): the bombs' and flames' danger timeline as extra input planes.

Plane ``k - 1`` (``k = 1 .. K``) marks the cells that are deadly after step ``k`` from now on the danger timeline of
:func:`pomrl.agents.safe_random.danger_timeline` (every bomb's blast at the step it explodes, chain reactions
included, and the three steps its flames burn; standing flames for their remaining life; rays traced on the
current board). The timeline does not depend on the seat: it is a map of where fire will be, not a judgement of
any action. Which move escapes it (the safe-action filter's reachability, and the Bomb action's own blast) is left
to the network. A deviation from the paper's 28 planes, off by default (``K = 0``); see docs/training.md.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..agents.safe_random import T_MAX, danger_timeline
from ..sim.constants import NCELLS

#: the most danger planes a model can ask for (the timeline's slots after step 1 .. T_MAX - 1)
DANGER_PLANES_MAX = T_MAX - 1


@njit(cache=True)
def danger_planes_batch(states, out):
    """Write the danger planes of every state ``states[b]`` (int16 [n, S]) into ``out`` (float32 [n, K, 8, 8],
    ``K <= DANGER_PLANES_MAX``): ``out[b, k - 1]`` is 1 on the cells deadly after step ``k``, else 0."""
    cells = np.empty(NCELLS, np.int16)
    blasts = np.empty(NCELLS, np.int16)
    expl = np.empty(NCELLS, np.int16)
    deadly = np.empty(T_MAX, np.uint64)
    blocked = np.empty(T_MAX, np.uint64)
    K = out.shape[1]
    one = np.uint64(1)
    for b in range(states.shape[0]):
        danger_timeline(s=states[b], cells=cells, blasts=blasts, expl=expl, deadly=deadly, blocked=blocked)
        for k in range(K):
            bits = deadly[k + 1]
            for q in range(NCELLS):
                out[b, k, q // 8, q % 8] = 1.0 if (bits >> np.uint64(q)) & one else 0.0


def danger_planes(states: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` danger planes (float32 [n, k, 8, 8]) of the states ``states`` (int16 [n, S])."""
    if not 0 <= k <= DANGER_PLANES_MAX:
        raise ValueError(f"danger planes: expected 0..{DANGER_PLANES_MAX}, got {k}")
    states = np.ascontiguousarray(states, dtype=np.int16)
    out = np.zeros((states.shape[0], k, 8, 8), dtype=np.float32)
    if k:
        danger_planes_batch(states, out)
    return out


def with_danger_planes(planes: np.ndarray, states: np.ndarray, k: int) -> np.ndarray:
    """The student's input: the env's ``planes`` [n, 28, 8, 8] followed by the ``k`` danger planes of ``states``
    (``planes`` itself when ``k`` is 0)."""
    return np.concatenate([planes, danger_planes(states, k)], axis=1) if k else planes
