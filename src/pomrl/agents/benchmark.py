"""Agent benchmarks (``python -m pomrl.bench --only agents``):

* ``simple_agent_act_us``: one SimpleAgent decision on mid-game states (states from SimpleAgent vs SimpleAgent
  games at steps >= 10, each with the deciding agent's memory at that point), timed in a compiled loop.
* ``safe_random_act_us``: one safe_random decision on the same states.
* ``simple_vs_random_steps_per_s`` / ``simple_vs_simple_steps_per_s``: full game loops (both agents' act + sim
  step; board generation at each game start included) with :func:`pomrl.agents.match.play_games`.

Every figure is the median of several repeats in one process on one core. The reference figures are from
pomrl/data/reference_speed.json (Python 3.11 reference, same kind of 2-core VM) and architecture.md (C++ anchor).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from numba import njit

from pomrl.sim.constants import OFF_STEP, START_REFERENCE, STATE_SIZE
from pomrl.sim.core import is_done, new_workspace, step_ws
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rng

from .match import play_games
from .memory import MEM_PERSISTENT, MEMORY_SIZE
from .policy import SAFE_RANDOM, SIMPLE, act, reset_memory
from .simple import simple_act


@njit(cache=True)
def _mid_game_states(out_s, out_seat, out_mem, rng, ws):
    """SimpleAgent self-play; keep every 7th state from step 10 on (with the deciding seat and its memory)."""
    s = np.empty(STATE_SIZE, dtype=np.int16)
    mem = np.zeros((2, MEMORY_SIZE), dtype=np.int16)
    n = 0
    while n < out_s.shape[0]:
        reset(s, rng, START_REFERENCE)
        reset_memory(mem[0])
        reset_memory(mem[1])
        while not is_done(s) and n < out_s.shape[0]:
            if s[OFF_STEP] >= 10 and s[OFF_STEP] % 7 == 0:
                seat = n % 2
                out_s[n] = s
                out_seat[n] = seat
                out_mem[n] = mem[seat, :MEM_PERSISTENT]
                n += 1
            a0 = simple_act(s, 0, mem[0], rng)
            a1 = simple_act(s, 1, mem[1], rng)
            step_ws(s, a0, a1, ws)


@njit(cache=True)
def _time_acts(kind, states, seats, mems, rng, reps):
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    acc = 0
    for _ in range(reps):
        for i in range(states.shape[0]):
            mem[:MEM_PERSISTENT] = mems[i]
            acc += act(kind, states[i], seats[i], mem, rng)
    return acc


def _reference() -> dict:
    path = Path(__file__).resolve().parents[1] / "data" / "reference_speed.json"  # ships with the package
    try:
        return json.loads(path.read_text())["python311_numpy2"]
    except (OSError, KeyError, ValueError):
        return {}


def run(quick: bool = False) -> dict[str, dict]:
    """The agent figures: ``{name: {"value", "unit", "target", "reference"}}``."""
    repeats = 3 if quick else 7
    n_states = 500 if quick else 2000
    ref = _reference()
    rng = make_rng(12345)
    ws = new_workspace()
    states = np.zeros((n_states, STATE_SIZE), dtype=np.int16)
    seats = np.zeros(n_states, dtype=np.int64)
    mems = np.zeros((n_states, MEM_PERSISTENT), dtype=np.int16)
    _mid_game_states(states, seats, mems, rng, ws)
    reps = 2 if quick else 10

    def act_us(kind: int) -> float:
        _time_acts(kind, states[:10], seats[:10], mems[:10], rng, 1)  # compile / load
        per_act = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            _time_acts(kind, states, seats, mems, rng, reps)
            per_act.append((time.perf_counter() - t0) / (n_states * reps) * 1e6)
        return float(np.median(per_act))

    simple_us = act_us(SIMPLE)
    safe_us = act_us(SAFE_RANDOM)

    def loop_rate(kind1: str, games: int) -> float:
        play_games("simple", kind1, 2, 0)  # compile / load
        rates = []
        for r in range(repeats):
            t0 = time.perf_counter()
            res = play_games("simple", kind1, games, 1000 + r)
            rates.append(res["length"].sum() / (time.perf_counter() - t0))
        return float(np.median(rates))

    svr = loop_rate("random", 200 if quick else 2000)
    svs = loop_rate("simple", 20 if quick else 100)
    ref_act = ref.get("simple_vs_random", {}).get("act_ms_per_step_both_agents")
    ref_act2 = ref.get("simple_vs_simple", {}).get("act_ms_per_step_both_agents")
    ref_svr = ref.get("simple_vs_random", {}).get("loop_steps_per_s")
    ref_svs = ref.get("simple_vs_simple", {}).get("loop_steps_per_s")
    act_ref = "C++ ~0.7 us"
    if ref_act and ref_act2:
        act_ref = f"Python {ref_act * 1000:.0f}-{ref_act2 * 500:.0f} us; " + act_ref
    return {
        "simple_agent_act_us": {
            "value": simple_us,
            "unit": "us",
            "target": "<= 10",
            "reference": act_ref,
        },
        "safe_random_act_us": {"value": safe_us, "unit": "us", "target": None, "reference": None},
        "simple_vs_random_steps_per_s": {
            "value": svr,
            "unit": "steps/s",
            "target": None,
            "reference": f"Python {ref_svr:,.0f} steps/s (act + step)" if ref_svr else None,
        },
        "simple_vs_simple_steps_per_s": {
            "value": svs,
            "unit": "steps/s",
            "target": None,
            "reference": f"Python {ref_svs:,.0f} steps/s (act + step)" if ref_svs else None,
        },
    }
