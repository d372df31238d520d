"""The safe-action mask (``pomrl.agents.safe_random.safe_action_mask``): safe_random's reasoning as a mask.

``tests/data/safe_random_baseline.json.gz`` was recorded with safe_random *before* its refactor into
``safe_action_mask`` + a draw (``python tests/agents/test_safe_mask.py`` wrote it from the old code): for every
state of :func:`baseline_states` and both seats, the candidate list the old ``safe_random_act`` drew from (found
by replaying one-draw tapes) and the action it took from a live stream. The refactored code must reproduce both.
"""

from __future__ import annotations

import gzip
import hashlib
import json
from pathlib import Path

import numpy as np

from pomrl.agents import MEMORY_SIZE
from pomrl.agents.draws import make_tape
from pomrl.agents.safe_random import safe_action_mask, safe_action_mask_batch, safe_random_act
from pomrl.sim.ascii import parse
from pomrl.sim.constants import (
    A_ALIVE,
    A_BLAST,
    A_KICK,
    AGENT_FIELDS,
    OFF_AGENTS,
    OFF_NBOMBS,
    OFF_NFLAMES,
    OFF_STEP,
    START_RANDOM_CORNERS,
)
from pomrl.sim.core import is_done, new_state, step
from pomrl.sim.generate import reset
from pomrl.sim.rng import make_rng

BASELINE = Path(__file__).resolve().parents[1] / "data" / "safe_random_baseline.json.gz"
N_STATES = 3000


def baseline_states(n: int = N_STATES, seed: int = 11) -> np.ndarray:
    """``n`` live states with a bomb or a flame from random-vs-random games (every 2nd step), some with kick and
    a larger blast strength for one seat (so kicks and long blasts are covered)."""
    g = np.random.default_rng(seed)
    out = []
    game = 0
    while len(out) < n:
        s = new_state()
        reset(s, make_rng(seed * 100_000 + game), START_RANDOM_CORNERS)
        game += 1
        while not is_done(s) and len(out) < n:
            step(s, int(g.integers(6)), int(g.integers(6)))
            if is_done(s) or s[OFF_STEP] % 2 or s[OFF_NBOMBS] + s[OFF_NFLAMES] == 0:
                continue
            x = s.copy()
            seat = int(g.integers(2))
            if g.random() < 0.3:
                x[OFF_AGENTS + seat * AGENT_FIELDS + A_KICK] = 1
            if g.random() < 0.3:
                x[OFF_AGENTS + seat * AGENT_FIELDS + A_BLAST] = int(g.integers(1, 6))
            out.append(x)
    return np.stack(out)


def _digest(states: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(states).tobytes()).hexdigest()


def candidates(s: np.ndarray, seat: int) -> int:
    """The candidate list safe_random draws from, as a 6-bit mask (bit a = action a), found by replaying tapes."""
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    if s[OFF_AGENTS + seat * AGENT_FIELDS + A_ALIVE] == 0:
        return 1
    probe = make_tape([["random", 0.5]])
    safe_random_act(s, seat, mem, probe)
    n = int(probe[2 + 1])  # the kind of draw: a choice among n
    bits = 0
    for i in range(n):
        a = int(safe_random_act(s, seat, mem, make_tape([["choice", n, i]])))
        bits |= 1 << a
    assert bin(bits).count("1") == n
    return bits


def record(states: np.ndarray) -> dict:
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    masks, actions = [], []
    for i, s in enumerate(states):
        for seat in (0, 1):
            masks.append(candidates(s, seat))
            actions.append(int(safe_random_act(s, seat, mem, make_rng(7_000_000 + 2 * i + seat))))
    return {"n": len(states), "digest": _digest(states), "masks": masks, "actions": actions}


def test_safe_random_unchanged_by_the_refactor():
    """Same candidate lists and same actions (same streams) as the pre-refactor safe_random on 3,000 states."""
    base = json.loads(gzip.decompress(BASELINE.read_bytes()))
    states = baseline_states(base["n"])
    assert _digest(states) == base["digest"], "the state generator changed; the baseline no longer applies"
    now = record(states)
    assert now["masks"] == base["masks"]
    assert now["actions"] == base["actions"]
    # the baseline covers every kind of list: all 6, a strict subset, a single action
    sizes = {bin(m).count("1") for m in base["masks"]}
    assert {1, 6} <= sizes and len(sizes) >= 4


if __name__ == "__main__":
    BASELINE.write_bytes(gzip.compress(json.dumps(record(baseline_states())).encode()))
    print(f"wrote {BASELINE}")


def _mask(s, seat=0):
    out = np.zeros(6, dtype=np.bool_)
    safe_action_mask(s, seat, np.zeros(MEMORY_SIZE, dtype=np.int16), out)
    return {a for a in range(6) if out[a]}


def test_never_masks_every_action():
    base = json.loads(gzip.decompress(BASELINE.read_bytes()))
    states = baseline_states(base["n"])
    out = np.zeros((len(states), 6), dtype=np.bool_)
    for seat in (0, 1):
        safe_action_mask_batch(states, np.full(len(states), seat), np.zeros(MEMORY_SIZE, dtype=np.int16), out)
        assert out.any(axis=1).all()
        bits = out @ (1 << np.arange(6))
        assert bits.tolist() == base["masks"][seat::2]  # the mask is safe_random's candidate list
    # boxed in by rigid walls on a bomb about to explode: nothing is safe, and every first step is deadly
    boxed = parse("""
        # # # . . . . .
        # 0 # . . . . .
        # # # . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        agent0 pos=1,1
        bomb 1,1 owner=0 life=1 blast=2
    """)
    assert _mask(boxed) == set(range(6))  # the last resort: all six


def test_never_steps_into_flames_and_leaves_a_blast_with_an_escape():
    flames = parse("""
        . . . . . . . .
        . . . . . . . .
        . . . f . . . .
        . . f 0 f . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
    """)
    assert _mask(flames) == {0, 2, 5}  # Stop, Down, Bomb (it can still walk away from its bomb, down)
    blast = parse("""
        . . . . . . . .
        . . . . . . . .
        . . . # . . . .
        . . . 0 b . . .
        . . . # . . . .
        . . . . . . . .
        . . . . . . . .
        . . . . . . . 1
        bomb 3,4 owner=1 life=2 blast=3
    """)
    assert _mask(blast) == {3}  # in the bomb's row with walls above and below: only Left leads out in time
    # an agent that follows the mask against a standing opponent never dies in 100 steps from either position
    rng = np.random.default_rng(0)
    for s0 in (flames, blast):
        s = s0.copy()
        for _ in range(100):
            if is_done(s):
                break
            a = int(rng.choice(sorted(_mask(s))))
            step(s, a, 0)
            assert s[OFF_AGENTS + A_ALIVE] == 1
