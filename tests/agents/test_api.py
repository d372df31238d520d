"""The agent API of docs/design.md: kind ids, memory rows, the compiled act dispatch."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from pomrl.agents import MEMORY_SIZE, OPPONENTS, act, opponent_id, reset_memory
from pomrl.agents.memory import MEM_PERSISTENT
from pomrl.sim import make_rng, new_state, reset
from pomrl.sim.constants import A_ALIVE, AGENT_FIELDS, OFF_AGENTS
from pomrl.sim.rng import randint


def _fresh_game(seed):
    s = new_state()
    reset(s, make_rng(seed), 0)
    return s


def test_opponent_ids():
    assert OPPONENTS == {"static": 0, "random": 1, "simple": 2, "safe_random": 3}
    for name, k in OPPONENTS.items():
        assert opponent_id(name) == k
    with pytest.raises(ValueError, match="unknown agent 'simpel'"):
        opponent_id("simpel")


def test_reset_memory_clears_the_row():
    mem = np.arange(MEMORY_SIZE, dtype=np.int16)
    reset_memory(mem)
    assert MEMORY_SIZE > MEM_PERSISTENT
    assert not mem.any()


def test_static_always_stops():
    s = _fresh_game(1)
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    rng = make_rng(0)
    before = rng.copy()
    assert all(act(0, s, seat, mem, rng) == 0 for seat in (0, 1) for _ in range(20))
    assert rng[0] == before[0]  # draws nothing


def test_random_is_randint_6_of_the_stream():
    s = _fresh_game(2)
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    r1, r2 = make_rng(5), make_rng(5)
    got = [act(1, s, 0, mem, r1) for _ in range(3000)]
    want = [randint(r2, 6) for _ in range(3000)]
    assert got == want
    counts = np.bincount(got, minlength=6)
    assert counts.min() > 400  # every action drawn (expected 500 each)


def test_unknown_kind_raises():
    s = _fresh_game(3)
    with pytest.raises(ValueError):
        act(7, s, 0, np.zeros(MEMORY_SIZE, dtype=np.int16), make_rng(0))


@njit(cache=True)
def _act_from_numba(kind, s, seat, mem, rng):
    return act(kind, s, seat, mem, rng)


@pytest.mark.parametrize("kind", [0, 1, 2, 3])
def test_act_callable_from_numba_and_dead_agents(kind):
    s = _fresh_game(4)
    mem = np.zeros(MEMORY_SIZE, dtype=np.int16)
    for seat in (0, 1):
        a = _act_from_numba(kind, s, seat, np.zeros(MEMORY_SIZE, dtype=np.int16), make_rng(seat))
        assert 0 <= a <= 5
        assert a == act(kind, s, seat, np.zeros(MEMORY_SIZE, dtype=np.int16), make_rng(seat))
    if kind in (2, 3):  # the rule-based agents stop when dead
        s[OFF_AGENTS + AGENT_FIELDS + A_ALIVE] = 0
        assert act(kind, s, 1, mem, make_rng(0)) == 0
