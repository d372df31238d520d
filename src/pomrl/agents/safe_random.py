"""A random player that avoids obviously fatal moves. (In progress: currently uniform random.)"""

from __future__ import annotations

from numba import njit

from .draws import choice


@njit(cache=True)
def safe_random_act(s, seat, mem, src):
    """A filtered random action of agent ``seat`` in state ``s``."""
    return choice(src, 6)
