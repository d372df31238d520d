"""Speed of the learner's view: ``python -m pomrl.bench --only features``.

``featurize_ns``: one :func:`pomrl.features.featurize` call (28 planes for one seat) on mid-game states, timed
inside a compiled loop over 512 states collected from random-vs-random games (so the figure holds no Python
overhead), median of repeats, one core. ``update_tracker_ns`` and ``action_mask_ns`` are timed the same way.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from ..sim.constants import STATE_SIZE
from ..sim.core import is_done, new_workspace, step_ws
from ..sim.generate import reset
from ..sim.rng import make_rng, randint
from .planes import NUM_PLANES, action_mask, featurize, new_trackers, update_tracker


@njit(cache=True)
def _collect_states(n, rng, ws):
    """``n`` (previous, next) state pairs from random-vs-random games, one pair every 7 steps."""
    prev = np.zeros((n, STATE_SIZE), dtype=np.int16)
    nxt = np.zeros((n, STATE_SIZE), dtype=np.int16)
    s = np.zeros(STATE_SIZE, dtype=np.int16)
    reset(s, rng, 1)
    i = 0
    t = 0
    while i < n:
        if is_done(s):
            reset(s, rng, 1)
        p = s.copy()
        step_ws(s, randint(rng, 6), randint(rng, 6), ws)
        t += 1
        if t % 7 == 0:
            prev[i] = p
            nxt[i] = s
            i += 1
    return prev, nxt


@njit(cache=True)
def _time_featurize(states, trackers, out, reps):
    acc = 0.0
    for _ in range(reps):
        for b in range(states.shape[0]):
            featurize(states[b], trackers[b], b & 1, out)
            acc += out[13, 0, 0]
    return acc


@njit(cache=True)
def _time_update(prev, nxt, trackers, reps):
    acc = 0
    for _ in range(reps):
        for b in range(prev.shape[0]):
            update_tracker(trackers[b], prev[b], nxt[b], b & 1)
            acc += trackers[b, 3]
    return acc


@njit(cache=True)
def _time_mask(states, out6, reps):
    acc = 0
    for _ in range(reps):
        for b in range(states.shape[0]):
            action_mask(states[b], b & 1, out6)
            acc += out6[5]
    return acc


def _median_ns(fn, calls: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn()
        times.append((time.perf_counter_ns() - t0) / calls)
    return float(np.median(times))


def run(quick: bool = False) -> dict:
    """The feature figures (see the module docstring)."""
    n = 512
    reps = 20 if quick else 200
    repeats = 3 if quick else 9
    prev, nxt = _collect_states(n, make_rng(0), new_workspace())
    trackers = new_trackers(n)
    out = np.zeros((NUM_PLANES, 8, 8), dtype=np.float32)
    out6 = np.zeros(6, dtype=np.bool_)
    _time_featurize(nxt, trackers, out, 1)  # compile / warm up
    _time_update(prev, nxt, trackers, 1)
    _time_mask(nxt, out6, 1)
    feat = _median_ns(lambda: _time_featurize(nxt, trackers, out, reps), n * reps, repeats)
    upd = _median_ns(lambda: _time_update(prev, nxt, trackers, reps), n * reps, repeats)
    msk = _median_ns(lambda: _time_mask(nxt, out6, reps), n * reps, repeats)
    return {
        "featurize_ns": {"value": feat, "unit": "ns", "target": "<= 1000", "reference": None},
        "update_tracker_ns": {"value": upd, "unit": "ns", "target": None, "reference": None},
        "action_mask_ns": {"value": msk, "unit": "ns", "target": None, "reference": None},
    }
