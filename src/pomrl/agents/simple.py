"""SimpleAgent (rules.md §9.1), compiled with numba, on the flat sim state. (In progress.)"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def simple_act(s, seat, mem, src):
    """The SimpleAgent action of agent ``seat`` in state ``s``."""
    raise NotImplementedError("SimpleAgent is not implemented yet")
