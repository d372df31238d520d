"""The agent API (docs/design.md "Agents"): kind ids, per-seat memory rows and one compiled ``act``."""

from __future__ import annotations

from numba import njit

from pomrl.sim.rng import randint

from .memory import MEMORY_SIZE
from .safe_random import safe_random_act
from .simple import simple_act

OPPONENTS = {"static": 0, "random": 1, "simple": 2, "safe_random": 3}
STATIC, RANDOM, SIMPLE, SAFE_RANDOM = 0, 1, 2, 3


def opponent_id(name: str) -> int:
    """Map an agent name (static | random | simple | safe_random) to its kind id; ValueError otherwise."""
    if name not in OPPONENTS:
        raise ValueError(f"unknown agent {name!r}; expected one of {sorted(OPPONENTS)}")
    return OPPONENTS[name]


@njit(cache=True)
def reset_memory(mem):
    """Clear one memory row (``int16[MEMORY_SIZE]``) at a game start."""
    for i in range(MEMORY_SIZE):
        mem[i] = 0


@njit(cache=True)
def act(kind, s, seat, mem, rng):
    """The action (0..5) of agent ``seat`` (0/1) in state ``s`` for agent kind ``kind``.

    ``mem`` is this seat's memory row for the current game; ``rng`` a ``uint64[1]`` stream of
    :mod:`pomrl.sim.rng` (SimpleAgent also accepts a replay tape, see :mod:`pomrl.agents.draws`).
    static: always Stop. random: uniform over 0..5 (``randint(rng, 6)``). simple: SimpleAgent (rules.md §9.1).
    safe_random: see :mod:`pomrl.agents.safe_random`.
    """
    if kind == STATIC:
        return 0
    if kind == RANDOM:
        return randint(rng, 6)
    if kind == SIMPLE:
        return simple_act(s, seat, mem, rng)
    if kind == SAFE_RANDOM:
        return safe_random_act(s, seat, mem, rng)
    raise ValueError("unknown agent kind")
