"""pomrl.agents: the built-in players on the sim state (static, random, SimpleAgent, safe_random).

API (docs/design.md): :data:`OPPONENTS` (name -> kind id), :func:`opponent_id`, :data:`MEMORY_SIZE` (one
``int16`` memory row per game and seat), :func:`reset_memory` (njit) and :func:`act` (njit)
``act(kind, s, seat, mem, rng) -> int``.
"""

from .memory import MEMORY_SIZE
from .policy import OPPONENTS, RANDOM, SAFE_RANDOM, SIMPLE, STATIC, act, opponent_id, reset_memory

__all__ = [
    "MEMORY_SIZE",
    "OPPONENTS",
    "RANDOM",
    "SAFE_RANDOM",
    "SIMPLE",
    "STATIC",
    "act",
    "opponent_id",
    "reset_memory",
]
