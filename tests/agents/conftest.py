"""Helpers for the agent tests: small drawn positions turned into sim states."""

from __future__ import annotations

import numpy as np
import pytest

from pomrl.agents import MEMORY_SIZE
from pomrl.sim.jsonio import state_from_json

SYMBOLS = {".": 0, "#": 1, "+": 2, "b": 3, "f": 4, "a": 6, "r": 7, "k": 8, "0": 10, "1": 11}


def drawn_state(rows, bombs=(), flames=None, agents=None, step_count=10):
    """A state from 8 drawn rows (symbols of ``SYMBOLS``; a ``b`` cell needs an entry in ``bombs``).

    ``bombs``: (row, col, owner, life, blast) tuples, in list order; ``flames``: (row, col, life) tuples (default:
    life 2 on every ``f`` cell); ``agents``: per agent id, a dict overriding ammo / blast_strength / can_kick /
    is_alive / position (default: the cell drawn as its id; an agent standing on a bomb needs ``position``).
    """
    board = [[SYMBOLS[ch] for ch in row.replace(" ", "")] for row in rows]
    assert len(board) == 8 and all(len(r) == 8 for r in board)
    pos = {v - 10: [r, c] for r in range(8) for c in range(8) if (v := board[r][c]) in (10, 11)}
    ags = []
    for i in range(2):
        a = {
            "agent_id": i,
            "is_alive": True,
            "position": pos.get(i, [0, 0]),
            "ammo": 1,
            "blast_strength": 2,
            "can_kick": False,
        }
        a.update((agents or {}).get(i, {}))
        ags.append(a)
    if flames is None:
        flames = [(r, c, 2) for r in range(8) for c in range(8) if board[r][c] == 4]
    return state_from_json(
        {
            "step_count": step_count,
            "board": board,
            "agents": ags,
            "bombs": [
                {"position": [r, c], "bomber_id": o, "life": life, "blast_strength": bl, "moving_direction": None}
                for r, c, o, life, bl in bombs
            ],
            "flames": [{"position": [r, c], "life": life} for r, c, life in flames],
            "items": [],
        }
    )


@pytest.fixture
def drawn():
    """:func:`drawn_state` as a fixture (test files are not a package here)."""
    return drawn_state


@pytest.fixture
def fresh_mem():
    return np.zeros(MEMORY_SIZE, dtype=np.int16)
