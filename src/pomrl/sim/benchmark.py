"""Simulator benchmark (``python -m pomrl.bench --only sim``), following the protocol of the C++ anchor:

* ``sim_step_ns``: random play with all 6 actions for both agents; when a game ends the next one starts from a
  pre-generated board (a state copy); the copies are timed on their own and subtracted, so the figure is step only.
* ``sim_copy_ns``: one state copy into a preallocated state.
* ``sim_reset_us``: one board generation (rules.md §3, with its rejection loop) on its own.
* ``rollouts_per_s``: copy a mid-game state, then up to 25 random steps (stopping at the game's end).

Every figure is the median of several repeats in one process on one core.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from .constants import START_REFERENCE, STATE_SIZE
from .core import copy_state, is_done, new_workspace, step_ws
from .generate import reset
from .rng import make_rng, randint


@njit(cache=True)
def _play_from_bank(bank, n_steps, rng, ws, s):
    steps = 0
    resets = 0
    i = 0
    copy_state(s, bank[0])
    while steps < n_steps:
        step_ws(s, randint(rng, 6), randint(rng, 6), ws)
        steps += 1
        if is_done(s):
            i = (i + 1) % bank.shape[0]
            copy_state(s, bank[i])
            resets += 1
    return resets


@njit(cache=True)
def _copies(bank, n, s):
    acc = 0
    for j in range(n):
        copy_state(s, bank[j % bank.shape[0]])
        acc += s[j % STATE_SIZE]
    return acc


@njit(cache=True)
def _resets(n, rng, s):
    acc = 0
    for _ in range(n):
        reset(s, rng, START_REFERENCE)
        acc += s[10]
    return acc


@njit(cache=True)
def _mid_game_states(bank, rng, ws, out):
    """Random play from the bank; keep the state at a random step 5..20 of games still running then."""
    n = 0
    s = np.empty(STATE_SIZE, dtype=np.int16)
    while n < out.shape[0]:
        copy_state(s, bank[randint(rng, bank.shape[0])])
        target = 5 + randint(rng, 16)
        t = 0
        while not is_done(s) and t < target:
            step_ws(s, randint(rng, 6), randint(rng, 6), ws)
            t += 1
        if t == target and not is_done(s):
            copy_state(out[n], s)
            n += 1


@njit(cache=True)
def random_rollouts(roots, n, depth, rng, ws, s):
    """``n`` uniformly random playouts of both players, from ``roots`` in turn (copy into ``s``, then step to the
    end of the game or ``depth`` steps); returns the steps made."""
    total = 0
    for j in range(n):
        copy_state(s, roots[j % roots.shape[0]])
        d = 0
        while d < depth and not is_done(s):
            step_ws(s, randint(rng, 6), randint(rng, 6), ws)
            d += 1
        total += d
    return total


def make_bank(n: int, seed: int) -> np.ndarray:
    """``n`` freshly generated boards (reference start positions)."""
    rng = make_rng(seed)
    bank = np.zeros((n, STATE_SIZE), dtype=np.int16)
    for i in range(n):
        reset(bank[i], rng, START_REFERENCE)
    return bank


def _median_time(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def run(quick: bool = False) -> dict[str, dict]:
    repeats = 3 if quick else 7
    n_steps = 200_000 if quick else 2_000_000
    bank = make_bank(1000, seed=1)
    rng = make_rng(2)
    ws = new_workspace()
    s = np.zeros(STATE_SIZE, dtype=np.int16)
    # warm up (compilation is not timed)
    _play_from_bank(bank, 100, rng, ws, s)
    _copies(bank, 10, s)
    _resets(2, rng, s)
    roots = np.zeros((512, STATE_SIZE), dtype=np.int16)
    _mid_game_states(bank, rng, ws, roots)
    random_rollouts(roots, 10, 25, rng, ws, s)

    resets = _play_from_bank(bank, n_steps, make_rng(3), ws, s)
    n_copy = 2_000_000 if not quick else 200_000
    t_copy = _median_time(lambda: _copies(bank, n_copy, s), repeats) / n_copy
    t_play = _median_time(lambda: _play_from_bank(bank, n_steps, make_rng(3), ws, s), repeats)
    step_ns = (t_play - resets * t_copy) / n_steps * 1e9
    n_reset = 20_000 if not quick else 2_000
    reset_us = _median_time(lambda: _resets(n_reset, rng, s), repeats) / n_reset * 1e6
    n_roll = 200_000 if not quick else 20_000
    t_roll = _median_time(lambda: random_rollouts(roots, n_roll, 25, rng, ws, s), repeats)
    mean_len = random_rollouts(roots, n_roll, 25, make_rng(4), ws, s) / n_roll
    ref = "ref Python ~41,000 ns; C++ ~150 ns"
    return {
        "sim_step_ns": {"value": step_ns, "unit": "ns", "target": "<= 150", "reference": ref},
        "sim_copy_ns": {
            "value": t_copy * 1e9,
            "unit": "ns",
            "target": "<= 100",
            "reference": "ref JSON clone ~72,000 ns; C++ ~21 ns",
        },
        "sim_reset_us": {"value": reset_us, "unit": "us", "target": "<= 20", "reference": "ref ~360 us; C++ ~2.7 us"},
        "rollouts_per_s": {
            "value": n_roll / t_roll,
            "unit": "1/s",
            "target": ">= 150,000",
            "reference": f"ref ~1.6K/s; C++ ~420K/s (mean rollout length here {mean_len:.1f})",
        },
    }
