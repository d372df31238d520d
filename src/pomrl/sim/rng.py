"""A tiny explicit random stream for compiled code (splitmix64).

Every consumer of randomness (board generation, random players, SimpleAgent, MCTS) owns a ``uint64[1]`` state
array and draws from it; nothing uses a global RNG, so one run seed fixes everything. ``uniform`` returns a float
in [0, 1); ``randint(rng, n)`` = floor(uniform * n), which is also how a recorded ``["choice", n, idx]`` draw can
be replayed as the uniform (idx + 0.5) / n.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0


@njit(cache=True, inline="always")
def next_u64(rng):
    """Advance the stream ``rng`` (uint64[1]) and return 64 random bits."""
    z = rng[0] + _GOLDEN
    rng[0] = z
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def uniform(rng):
    """A float in [0, 1) with 53 random bits."""
    return float(next_u64(rng) >> _S11) * _INV53


@njit(cache=True, inline="always")
def randint(rng, n):
    """An int uniform in [0, n): floor(uniform * n)."""
    return int(uniform(rng) * n)


def make_rng(seed: int) -> np.ndarray:
    """One stream from an integer seed (hashed through numpy's SeedSequence)."""
    return np.random.SeedSequence(int(seed)).generate_state(1, dtype=np.uint64).copy()


def make_rngs(seed: int, n: int) -> np.ndarray:
    """``n`` independent streams, shape [n, 1], derived from one seed."""
    st = np.random.SeedSequence(int(seed)).generate_state(n, dtype=np.uint64)
    return st.reshape(n, 1).copy()
